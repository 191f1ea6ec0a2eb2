#!/usr/bin/env bash
# Merges the fig3d shards into results/fig3d-merged (checks that every
# session of the plan is present exactly once). See fig3d.sbatch.
#SBATCH --job-name=idmp-fig3d-merge
#SBATCH --output=results/slurm/fig3d-merge.log
set -euo pipefail
exec target/debug/idmp merge --out results/fig3d-merged --force results/slurm/fig3d-shard-*
