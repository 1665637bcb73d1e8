#!/bin/bash
# The two pairs of RESULTS.md: pair 1 ran with "for v in old new" (outputs /tmp/sbs_*), pair 2 as
# below. /tmp/old is a fresh clone at dfcd794, /tmp/new one at 4966f2b.
export OMP_NUM_THREADS=1
PY=/work/main/.venv/bin/python
for v in new old; do
  cd /tmp/$v
  s=$(date +%s.%N)
  $PY -m benchmarks.coachgan_transfer --out /tmp/sbs2_$v --no-progress > /tmp/sbs2_$v.log 2>&1
  e=$(date +%s.%N)
  echo "$v $(git log --oneline -1 | cut -c1-7) $(echo "$e - $s" | bc) s $(date -u +%H:%M)" >> /tmp/sbs_times.txt
done
