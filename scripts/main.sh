#!/usr/bin/env bash
# Install everything, then run the main job on the bundled real LIGGGHTS fixtures:
# events -> observables for each run (on a dask LocalCluster), combined + fitted,
# the paper's figures, and an HTML report.  Results land in out/fixtures/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
out=out/fixtures
.venv/bin/collisio sweep fixtures/silo_D3_clog fixtures/silo_D6_flow -o "$out" --workers 2
.venv/bin/collisio plot "$out"
.venv/bin/collisio report "$out"
for run in fixtures/silo_D3_clog fixtures/silo_D6_flow; do
  echo "== $run"
  .venv/bin/collisio analyze "$run"/traj.dump.gz -o "$out/runs/$(basename "$run")"
done
echo "main: results in $out/ (report: $out/report.html)"
