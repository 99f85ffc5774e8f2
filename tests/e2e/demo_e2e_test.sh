#!/usr/bin/env bash
# The main job end to end (ctest label e2e): deploy/demo.sh with every binary on ephemeral loopback ports, a
# short session in a small warehouse with typed commands, then checks what a user gets: the five services
# healthy (the demo probes them), every output file, counts scored against ground truth, every service
# stopped by SIGTERM, and the SQLite database intact afterwards.
# The tolerances leave room under what the system reaches now: seven 40 s runs with the builtin detector and
# the rl policy (2026-12-17, two of them with an inventory evaluation on the other core) counted 16-20 boxes at
# precision 1.000 with no double count. Runs at an earlier state (frontier policy, before the map creator's
# face size test) had 5 and 7 double counts, which this test still fails. At most one double count is
# allowed: the demo maps the newest frames and drops the rest (a queue of 2), so what it maps depends on the
# machine's load, and 3 of 16 runs on 2026-12-20 had exactly one (the one kept: a single-observation face
# behind a counted box). The issue's goal of none is measured where it is reproducible, by `rackscan-eval
# inventory`, and is
# not met yet (1 to 8 double counts on the development seeds; services/inventory_mapping/map/README.md).
#   demo_e2e_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
source_dir="$1"
build_dir="$2"
work=$(mktemp -d)
# A failed run keeps its folder (the demo's output, map.png, counts.csv, inventory.db and the service logs),
# because a double count can only be read there.
trap 'status=$?; if [ "$status" -eq 0 ]; then rm -rf "$work"; else echo "demo_e2e_test: kept $work" >&2; fi' EXIT
cd "$work"
export DEMO_OUT="$work/out" DEMO_WAREHOUSE=small DEMO_SECONDS="${E2E_SECONDS:-40}" DEMO_INPUT=text DEMO_SEED=11
bash "$source_dir/deploy/demo.sh" "$build_dir" > "$work/demo.txt" 2>&1 || { cat "$work/demo.txt"; exit 1; }
cat "$work/demo.txt"
fail() { echo "demo_e2e_test: $*" >&2; exit 1; }
grep -q "all five services report SERVING" "$work/demo.txt" || fail "the services were not all healthy"
grep -q "frames [1-9][0-9]*  counted boxes" "$work/demo.txt" || fail "the progress line never showed a mapped frame"
grep -q "demo: ended at the " "$work/demo.txt" || fail "the demo did not say why it ended"
for file in map.png inventory.db counts.csv summary.json; do
  [ -s "$DEMO_OUT/$file" ] || fail "out/$file is missing or empty"
done
[ "$(head -c 8 "$DEMO_OUT/map.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "map.png is not a PNG"
# No service outlives the demo.
for ports in "$DEMO_OUT"/run/*.ports; do
  port=$(sed -n 's/.*grpc=[^:]*:\([0-9]*\).*/\1/p' "$ports")
  if "$build_dir/bin/rackscan-probe" --address "127.0.0.1:$port" --timeout_s 1 > /dev/null 2>&1; then
    fail "a service still answers on port $port after the demo"
  fi
done
python3 - "$DEMO_OUT" <<'PY'
import json, sqlite3, sys
out = sys.argv[1]
summary = json.load(open(out + "/summary.json"))
print("summary:", json.dumps(summary))
for key in ("precision", "recall", "double_counts", "counted", "ground_truth_boxes", "seconds"):
    assert key in summary, "summary.json has no " + key
assert summary["counted"] >= 5, "only %d boxes counted" % summary["counted"]
assert summary["double_counts"] <= 1, "%d double counts among %d counted boxes" % (
    summary["double_counts"], summary["counted"])
assert summary["precision"] >= 0.75, "precision %.3f < 0.75" % summary["precision"]
db = sqlite3.connect("file:%s/inventory.db?mode=ro" % out, uri=True)
assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "the database is damaged"
rows = sum(1 for line in open(out + "/counts.csv") if line.startswith("item,"))
racks = summary["per_rack"]
assert sum(r["counted"] for r in racks) == summary["counted"], "per_rack counted does not add up"
assert sum(r["truth"] for r in racks) == summary["ground_truth_boxes"], "per_rack truth does not add up"
assert all(r["matched"] <= r["truth"] for r in racks), "a rack matched more boxes than it holds"
assert 0.0 < summary["face_coverage"] <= 1.0, "face coverage %s after a run" % summary["face_coverage"]
assert rows == summary["counted"], "counts.csv has %d items, the summary %d" % (rows, summary["counted"])
PY
echo "demo_e2e_test: ok"
