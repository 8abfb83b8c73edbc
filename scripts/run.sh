#!/usr/bin/env bash
# The main job: set up (first time only), then the fast reproduction:
#   1. the simulator: mazes, robot rollouts and shortest drives, throughput (figures/);
#   2. the classic tabular results (Sutton et al. 1999, Bacon et al. 2017) in fast mode,
#      each with the paper's claim and whether ours agrees (results/fast-figures/;
#      the full-size figures in figures/ come from `hrl-teach figures`);
#   3. the four experiments of Johnson & Weitzenfeld at the fast scale (3 seeds, a
#      40,000-step cap; experiment 1 on the smallest maze only): Option-Critic and PPO
#      trained batched over seeds, the paper's table beside ours and each claim's
#      statsmodels test (results/exp*-fast/). Interrupted, run it again: it resumes.
#      The paper's scale is `hrl-teach experiment all` (hours, not days).
# Extra arguments go to `hrl-teach demo` (e.g. --steps 500).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
hrl-teach demo --fast "$@"
echo
hrl-teach figures --fast --outdir results/fast-figures
echo
hrl-teach experiment all --fast
