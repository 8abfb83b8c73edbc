#!/usr/bin/env bash
# The main job: set up (first time only), then the fast reproduction:
#   1. the simulator: mazes, robot rollouts and shortest drives, throughput (figures/);
#   2. the classic tabular results (Sutton et al. 1999, Bacon et al. 2017) in fast mode,
#      each with the paper's claim and whether ours agrees (results/fast-figures/;
#      the full-size figures in figures/ come from `hrl-teach figures`);
#   3. the paper's two deep agents on its smallest maze, briefly: Option-Critic (3 seeds in
#      lockstep) and PPO with the paper's network (1 seed), each to a small step cap
#      (results/fast-oc/, results/fast-ppo/: episodes, convergence, learning curves).
# Extra arguments go to `hrl-teach demo` (e.g. --steps 500).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
hrl-teach demo --fast "$@"
echo
hrl-teach figures --fast --outdir results/fast-figures
echo
echo "The deep agents on one_room_small_obstacles (the paper, in Webots: OC path 19.2, PPO 17.4)"
hrl-teach train option-critic --maze one_room_small_obstacles --seeds 0 1 2 --step-cap 60000 --fresh --out results/fast-oc
hrl-teach train ppo --maze one_room_small_obstacles --seeds 0 --step-cap 40000 --fresh --out results/fast-ppo
