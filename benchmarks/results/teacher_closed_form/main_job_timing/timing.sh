#!/bin/bash
# Side by side on a quiet machine: the job before (fe72e1c) and after (57b9695), seed 0, each timed whole
# /tmp/tm_before and /tmp/tm_after are fresh clones of the two commits; pairs 2 and 4 ran "after before".
for name in before after; do
  cd /tmp/tm_$name
  rm -rf /tmp/tm_out_$name
  start=$(date +%s.%N)
  PYTHONPATH=/tmp/tm_$name /work/main/.venv/bin/python -m benchmarks.coachgan_transfer --out /tmp/tm_out_$name --no-progress > /tmp/tm_$name.log 2>&1
  end=$(date +%s.%N)
  echo "$name $(git log --oneline | head -1 | cut -c1-7) whole command $(echo "$end - $start" | bc) s, started $(date -d @${start%.*} +%H:%M:%S)" >> /tmp/tm_times.txt
done
