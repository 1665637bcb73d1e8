# More of the check on tasks outside the benchmark set: Walker2d-v5 and Swimmer-v5, seeds 0-1,
# ModelBasedDDPG beside DDPG on the same seed, 30000 env steps each (from the repository root).
here=benchmarks/results/mbddpg_defaults/aside_tasks
mkdir -p $here/more
run() { OMP_NUM_THREADS=1 PYTHONPATH=. python $here/aside.py "$@" > $here/more/$1_$2_$3.json; }
for env in "Walker2d-v5 1000" "Swimmer-v5 50"; do
    set -- $env
    for seed in 0 1; do
        run "$1" ModelBasedDDPG $seed 30000 "$2" &
        run "$1" DDPG $seed 30000 "$2"
        wait
    done
done
