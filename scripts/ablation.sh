#!/usr/bin/env bash
# The ablation of docs/model.md section 10: each physical effect of the
# foot-bot switched off in turn (L = 4 m, camera 0.5 m, 100 runs per policy,
# seeds 1-100), V_f, E_e and m_v for RTSM and ARTM, as a markdown table.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p analysis
bin=target/release/analysis
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| robot | RTSM V_f | E_e | m_v | ARTM V_f | E_e | m_v |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
row() {
  local name=$1; shift
  "$bin" replicate --config fixtures/paper-L4.json --policy rtsm,artm --runs 100 \
    --first-seed 1 --quiet "$@" --json "$out/r.json" >/dev/null
  python3 - "$name" "$out/r.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[2]))
cells = []
for policy in ("rtsm", "artm"):
    c = next(r for r in d["results"] if r["policy"] == policy)
    cells += ["%.3f" % c["V_f"]["mean"], "%.1f %%" % (100 * c["E_e"]["mean"]), "%.1f" % c["m_v"]["mean"]]
print("| " + " | ".join([sys.argv[1]] + cells) + " |")
PY
}
contact=(--set 'sensing="contact"' --set sampled_control=false --set capture_gives_up=false)
row "the foot-bot (paper fixture)"
row "instant turns" --set wheel_axis=0.0 --set turn_slip_deg=0.0
row "turns 10x faster" --set wheel_axis=0.014
row "no turn slip" --set turn_slip_deg=0.0
row "no proportional steering" --set steer_tau=0.0
row "arrival at the rim" --set 'ground_sensors=[[0.0,0.0]]'
row "capture kept when the item leaves view" --set capture_gives_up=false
row "contact sensing instead of the IR cone" "${contact[@]}"
row "the idealised robot" "${contact[@]}" --set wheel_axis=0.0 --set turn_slip_deg=0.0 \
  --set 'ground_sensors=[[0.0,0.0]]' --set 'start_placement="lattice"'
row "the foot-bot with the old fit (camera 0.07 m)" --set camera_range=0.07
row "the idealised robot with the old fit" "${contact[@]}" --set wheel_axis=0.0 \
  --set turn_slip_deg=0.0 --set 'ground_sensors=[[0.0,0.0]]' --set 'start_placement="lattice"' \
  --set camera_range=0.07
