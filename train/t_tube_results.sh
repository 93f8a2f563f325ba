#!/usr/bin/env bash
# The README's learned-policy results on t_tube: expert, random masked, BC, BC + masked PPO and masked PPO from
# scratch, on both environments, each evaluated on held-out episodes (seeds from 1000: 200 single-arm, 100 dual-arm).
# The budgets per environment are "demonstrations fine-tuning-steps scratch-steps evaluation-episodes":
# SINGLE_BUDGET (default "500 6000 12000 200") and DUAL_BUDGET (default "200 4000 6000 100"), for a smaller run.
# Models go to runs/t_tube/, tables and plots to benchmarks/figures/sb3/.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-runs/t_tube}
FIG=benchmarks/figures/sb3
mkdir -p "$RUNS" "$FIG"
for ENV in SingleArmRegrasp-v0 DualArmRegrasp-v0; do
  if [ "$ENV" = SingleArmRegrasp-v0 ]; then BUDGET=${SINGLE_BUDGET:-500 6000 12000 200}; else BUDGET=${DUAL_BUDGET:-200 4000 6000 100}; fi
  read -r DEMOS FINETUNE SCRATCH EVAL <<< "$BUDGET"
  python train/train_bc.py --env "$ENV" --episodes "$DEMOS" --finetune "$FINETUNE" --out "$RUNS/$ENV/bc" --no-progress
  python train/train_sb3.py --env "$ENV" --algo maskable_ppo --timesteps "$SCRATCH" --out "$RUNS/$ENV/ppo" \
      --eval-freq 3000 --eval-episodes 20 --no-progress
  python train/evaluate.py --env "$ENV" --episodes "$EVAL" --seed 1000 --policies expert "random masked=random" \
      "BC=$RUNS/$ENV/bc/maskable_ppo_bc_$ENV.zip" "BC + masked PPO=$RUNS/$ENV/bc/finetune/maskable_ppo_$ENV.zip" \
      "masked PPO=$RUNS/$ENV/ppo/maskable_ppo_$ENV.zip" --plot "$FIG/$ENV.png" --json "$FIG/$ENV.json" \
      | grep -v '^pybullet build time' | tee "$FIG/$ENV.md"
done
