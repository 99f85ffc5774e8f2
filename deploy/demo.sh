#!/usr/bin/env bash
# make demo: the main job on loopback. Starts sensing, the simulator (a medium warehouse), inventory mapping,
# vehicle detection, navigation and speech intent; says "start counting" and "explore" as an operator would
# (WAVs made by espeak-ng, through the speech service; DEMO_INPUT=text types them; a misheard WAV falls back
# to typing, and says so); shows progress on one line (elapsed time, frames mapped, counted boxes, uncertain
# areas, rack face coverage); ends when the coverage goal or the time limit is reached; prints the counts per
# rack against the simulator's ground truth; stops every service with SIGTERM and writes out/map.png,
# out/inventory.db, out/counts.csv, out/counts_by_rack.txt and out/summary.json (the counts scored against the
# ground truth by `rackscan-eval score-map`).
#   DEMO_SECONDS (time limit, default 180)  DEMO_COVERAGE (face coverage goal in [0, 1], default 0.9)
#   DEMO_WAREHOUSE (medium)  DEMO_AGVS (1)  DEMO_SEED (7)  DEMO_OUT (out)  DEMO_POLICY (rl | frontier)
#   DEMO_POLICY_PATH (weights of the rl policy; empty: the shipped default)
set -euo pipefail
build_dir="${1:-build}"
bin="$build_dir/bin"
out="${DEMO_OUT:-out}"
seconds="${DEMO_SECONDS:-180}"
coverage_goal="${DEMO_COVERAGE:-0.9}"
warehouse="${DEMO_WAREHOUSE:-medium}"
agvs="${DEMO_AGVS:-1}"
seed="${DEMO_SEED:-7}"
run="$out/run"
mkdir -p "$out" "$run"
rm -f "$out/inventory.db" "$out/inventory.db-wal" "$out/inventory.db-shm" "$run"/*.ports "$run/layout.json" \
  "$run/truth.json"

for binary in rackscan-sensing rackscan-sim rackscan-inventory-mapping rackscan-vehicle-detection \
              rackscan-navigation rackscan-speech-intent rackscan-wms rackscan-operator rackscan-eval rackscan-probe; do
  [ -x "$bin/$binary" ] || { echo "demo: $bin/$binary is missing; run make first" >&2; exit 1; }
done

pids=()
stop_all() {  # SIGTERM to each, newest first; one still running 15 s later gets SIGKILL
  for (( i=${#pids[@]}-1; i>=0; i-- )); do kill -TERM "${pids[i]}" 2>/dev/null || true; done
  for _ in $(seq 1 150); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && break
    sleep 0.1
  done
  for pid in "${pids[@]}"; do
    if kill -0 "$pid" 2>/dev/null; then
      echo "demo: process $pid did not stop on SIGTERM within 15 s; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
    wait "$pid" 2>/dev/null || true
  done
}
trap stop_all EXIT

address_of() {  # waits for a ports file and prints its gRPC address
  for _ in $(seq 1 300); do
    [ -s "$1" ] && { sed -n 's/.*grpc=\([^ ]*\).*/\1/p' "$1"; return 0; }
    sleep 0.1
  done
  echo "demo: $1 did not appear; see $run/*.log" >&2
  return 1
}

echo "rackscan demo: $warehouse warehouse, $agvs AGV(s), seed $seed, $seconds s"
"$bin/rackscan-sensing" --listen 127.0.0.1:0 --ports_file "$run/sensing.ports" > "$run/sensing.log" 2>&1 &
pids+=($!)
sensing=$(address_of "$run/sensing.ports")

cat > "$run/navigation.pbtxt" <<CONFIG
server { listen_address: "127.0.0.1:0" ports_file: "$run/navigation.ports" }
sensing_address: "$sensing"
policy: "${DEMO_POLICY:-rl}"
policy_path: "${DEMO_POLICY_PATH:-}"
CONFIG
"$bin/rackscan-navigation" --config "$run/navigation.pbtxt" > "$run/navigation.log" 2>&1 &
pids+=($!)
navigation=$(address_of "$run/navigation.ports")

"$bin/rackscan-sim" --sensing "$sensing" --navigation "$navigation" --vehicles "$agvs" --seed "$seed" \
  --warehouse "$warehouse" --layout_out "$run/layout.json" --truth_out "$run/truth.json" > "$run/sim.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 300); do [ -s "$run/layout.json" ] && break; sleep 0.1; done
[ -s "$run/layout.json" ] || { echo "demo: the simulator wrote no $run/layout.json in 30 s; see $run/sim.log" >&2; exit 1; }

cat > "$run/inventory.pbtxt" <<CONFIG
server { listen_address: "127.0.0.1:0" ports_file: "$run/inventory.ports" }
sensing_address: "$sensing"
database_path: "$out/inventory.db"
layout_path: "$run/layout.json"
layout_warehouse: "warehouses/main"
CONFIG
"$bin/rackscan-inventory-mapping" --config "$run/inventory.pbtxt" > "$run/inventory.log" 2>&1 &
pids+=($!)
inventory=$(address_of "$run/inventory.ports")

# The layout's rack footprints are keep-out zones for the vehicle detector: no forklift drives inside a rack.
cat > "$run/vehicle_detection.pbtxt" <<CONFIG
server { listen_address: "127.0.0.1:0" ports_file: "$run/vehicle_detection.ports" }
sensing_address: "$sensing"
layout_path: "$run/layout.json"
CONFIG
"$bin/rackscan-vehicle-detection" --config "$run/vehicle_detection.pbtxt" > "$run/vehicle_detection.log" 2>&1 &
pids+=($!)
address_of "$run/vehicle_detection.ports" > /dev/null

cat > "$run/speech.pbtxt" <<CONFIG
server { listen_address: "127.0.0.1:0" ports_file: "$run/speech.ports" }
navigation_address: "$navigation"
inventory_mapping_address: "$inventory"
warehouse: "warehouses/main"
CONFIG
"$bin/rackscan-speech-intent" --config "$run/speech.pbtxt" > "$run/speech.log" 2>&1 &
pids+=($!)
speech=$(address_of "$run/speech.ports")
echo "services up: sensing $sensing, navigation $navigation, inventory $inventory, speech $speech"

operator=("$bin/rackscan-operator" --speech "$speech" --navigation "$navigation" --inventory "$inventory" --vehicle agv-1)
say() {  # $1 = words, $2 = the intent expected; speaks through espeak-ng, types the words if misheard
  if [ "${DEMO_INPUT:-wav}" = wav ] && command -v espeak-ng > /dev/null; then
    espeak-ng -w "$run/command.wav" "$1" 2> /dev/null
    if "${operator[@]}" say --wav "$run/command.wav" | tee "$run/say.txt" && grep -q "intent: *$2 " "$run/say.txt"; then
      return 0
    fi
    echo "demo: the spoken '$1' was not recognised as $2; typing it instead"
  fi
  "${operator[@]}" say --text "$1" || echo "demo: '$1' was not carried out (see the outcome above)"
}
sleep 2
say "start counting" start_count
say "explore" explore

session=$("$bin/rackscan-wms" --address "$inventory" --json sessions --warehouse main |
  python3 -c 'import json,sys; s=[x for x in json.load(sys.stdin).get("sessions",[]) if x.get("state")=="open"]; print(s[-1]["name"] if s else "")')
if [ -z "$session" ]; then
  echo "demo: no open session after 'start counting'; see $run/speech.log" >&2
  exit 1
fi
start=$(date +%s)
ended_by="time limit"
while :; do
  elapsed=$(( $(date +%s) - start ))
  # Prints the progress line's fields, then "goal" when the coverage goal is reached.
  progress=$("$bin/rackscan-wms" --address "$inventory" --json sessions --warehouse main |
    python3 -c 'import json,sys
s=[x for x in json.load(sys.stdin).get("sessions",[]) if x.get("name")==sys.argv[1]]
if not s: print("frames ?  counted boxes ?  uncertain areas ?  coverage ?"); sys.exit()
s=s[0]; c=s.get("face_coverage",0.0)
print("frames %d  counted boxes %d  uncertain areas %d  coverage %.0f %%%s" % (s.get("frames_mapped",0),
      s.get("counted_items",0), s.get("uncertain_areas",0), 100*c, "  goal" if c>=float(sys.argv[2]) else ""))' \
    "$session" "$coverage_goal" 2>/dev/null || echo "frames ?  counted boxes ?  uncertain areas ?  coverage ?")
  printf '\relapsed %4ds  %s  ' "$elapsed" "${progress%  goal}"
  if [[ "$progress" == *"  goal" ]]; then ended_by="coverage goal"; break; fi
  [ "$elapsed" -ge "$seconds" ] && break
  sleep 2
done
echo
echo "demo: ended at the $ended_by after $elapsed s"
vehicle_detection=$(address_of "$run/vehicle_detection.ports")
for address in "$sensing" "$navigation" "$inventory" "$vehicle_detection" "$speech"; do
  "$bin/rackscan-probe" --address "$address" --timeout_s 5 > /dev/null ||
    { echo "demo: the service at $address is not healthy; see $run/*.log" >&2; exit 1; }
done
echo "demo: all five services report SERVING"
"${operator[@]}" stop || true
"$bin/rackscan-wms" --address "$inventory" counts --session "$session" --group-by rack | tee "$out/counts_by_rack.txt"
"$bin/rackscan-wms" --address "$inventory" export --session "$session" --format csv --out "$out/counts.csv"
"$bin/rackscan-wms" --address "$inventory" render --session "$session" --out "$out/map.png"
"$bin/rackscan-eval" score-map --counts "$out/counts.csv" --truth "$run/truth.json" --json > "$run/score.json"
"$bin/rackscan-wms" --address "$inventory" end --session "$session" || true
python3 - "$out/summary.json" "$session" "$elapsed" "$warehouse" "$agvs" "$seed" "$run/score.json" "$ended_by" \
  "$progress" <<'PY'
import json, re, sys
path, session, seconds, warehouse, agvs, seed, score_path, ended_by, progress = sys.argv[1:]
score = json.load(open(score_path))
coverage = re.search(r"coverage (\d+) %", progress)
summary = {"session": session, "warehouse": warehouse, "agvs": int(agvs), "seed": int(seed),
           "seconds": int(seconds), "ended_by": ended_by,
           "face_coverage": int(coverage.group(1)) / 100 if coverage else None}
summary.update(score)
json.dump(summary, open(path, "w"), indent=1)
print("%-10s %8s %8s %8s" % ("rack", "counted", "truth", "matched"))
for rack in score["per_rack"]:
    print("%-10s %8d %8d %8d" % (rack["rack"] or "(none)", rack["counted"], rack["truth"], rack["matched"]))
# A figure over nothing (nothing counted, no box in the warehouse) is null in the score: printed n/a.
figure = lambda value: "n/a" if value is None else "%.3f" % value
print("demo: counted %d boxes of %d; precision %s, recall %s (of every box in the warehouse), "
      "double counts %d, uncertain areas %d" % (score["counted"], score["ground_truth_boxes"],
                                                figure(score["precision"]), figure(score["recall"]),
                                                score["double_counts"], score["uncertain_areas"]))
PY
echo "demo: wrote $out/map.png, $out/inventory.db, $out/counts.csv, $out/counts_by_rack.txt, $out/summary.json"
