# The check of the defaults on tasks outside the benchmark set: two at a time,
# ModelBasedDDPG beside DDPG on the same seed, 30000 env steps each (from the repository root).
here=benchmarks/results/mbddpg_defaults/aside_tasks
run() { OMP_NUM_THREADS=1 PYTHONPATH=. python $here/aside.py "$@" > $here/$1_$2_$3.json; }
for env in "HalfCheetah-v5 1500" "Hopper-v5 1000"; do
    set -- $env
    for seed in 0 1 2 3; do
        run "$1" ModelBasedDDPG $seed 30000 "$2" &
        run "$1" DDPG $seed 30000 "$2"
        wait
    done
done
