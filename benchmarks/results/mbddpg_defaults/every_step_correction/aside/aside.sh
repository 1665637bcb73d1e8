# n-step returns with every replayed action priced, twin critics and the normalised actor on
# Hopper-v5, a task outside the benchmark set: seeds 0-3, two at a time, 30000 env steps each,
# beside the defaults' and DDPG's runs in aside_tasks/ (from the repository root).
here=benchmarks/results/mbddpg_defaults/every_step_correction/aside
kwargs='{"n_steps": 3, "n_critics": 2, "normalize_actor_input": true}'
run() {
    OMP_NUM_THREADS=1 PYTHONPATH=. python benchmarks/results/mbddpg_defaults/aside_tasks/aside.py \
        Hopper-v5 ModelBasedDDPG "$1" 30000 1000 "$kwargs" > $here/Hopper-v5_ModelBasedDDPG_$1.json
}
for pair in "0 1" "2 3"; do
    set -- $pair
    run "$1" &
    run "$2"
    wait
done
