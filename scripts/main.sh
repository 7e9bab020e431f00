#!/usr/bin/env bash
# Install everything, then run the main job on the bundled real LIGGGHTS fixtures:
# events -> observables for each run (on a dask LocalCluster), combined + fitted,
# the paper's figures, and an HTML report.  Results land in out/fixtures/.
# Then what a newcomer came for: the paper's Table I and Figs. 4-7 from collisio's own
# 36-case campaign, rendered from the committed results (results/campaign/, no
# re-simulation) into out/campaign/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
out=out/fixtures
.venv/bin/collisio sweep fixtures/silo_D3_clog fixtures/silo_D6_flow -o "$out" --workers 2
.venv/bin/collisio plot "$out"
.venv/bin/collisio report "$out"
for run in fixtures/silo_D3_clog fixtures/silo_D6_flow; do
  echo "== $run"
  .venv/bin/collisio analyze "$run" -o "$out/runs/$(basename "$run")"
done
echo "main: fixture results in $out/ (report: $out/report.html)"

# The committed campaign: a copy, so that rendering never touches results/.
campaign=out/campaign
rm -rf "$campaign"
mkdir -p out
cp -r results/campaign "$campaign"
echo "== the paper's Table I and Figs. 4-7 from the committed campaign (results/campaign)"
.venv/bin/collisio campaign "$campaign" --write-up "$campaign/reproduction.md" \
  --figures "$campaign/figures/reproduction"
.venv/bin/collisio plot "$campaign"
.venv/bin/collisio report "$campaign" --title "collisio: the paper's campaign"
echo "main: campaign Table I and figures in $campaign/ (page: $campaign/reproduction.md," \
  "report: $campaign/report.html)"
