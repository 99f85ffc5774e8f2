#!/usr/bin/env bash
# make demo: runs what the project has built so far and says plainly what does not exist yet.
# The full main job (five services + simulator, spoken commands, live progress, out/ reports) is issue 10.
set -euo pipefail
build_dir="${1:-build}"
bin="$build_dir/bin"
out="out"
mkdir -p "$out"

echo "rackscan demo"
for service in rackscan-sensing rackscan-inventory-mapping rackscan-vehicle-detection rackscan-navigation \
               rackscan-speech-intent rackscan-sim; do
  if [ -x "$bin/$service" ]; then
    echo "  built:     $service"
  else
    echo "  not built: $service (does not exist yet)"
  fi
done

if [ ! -x "$bin/rackscan-bootstrap-test-server" ] || [ ! -x "$bin/rackscan-probe" ]; then
  echo "demo: the foundation binaries are missing from $bin" >&2
  exit 1
fi

# The foundation: a server built from common/ on an ephemeral loopback port, probed, then stopped by SIGTERM.
ports_file="$(mktemp)"
rm -f "$ports_file"
"$bin/rackscan-bootstrap-test-server" --listen 127.0.0.1:0 --metrics 127.0.0.1:0 --ports_file "$ports_file" &
server_pid=$!
trap 'kill "$server_pid" 2>/dev/null || true; rm -f "$ports_file"' EXIT
for _ in $(seq 1 100); do [ -s "$ports_file" ] && break; sleep 0.05; done
grpc_address="$(sed -n 's/.*grpc=\([^ ]*\).*/\1/p' "$ports_file")"
"$bin/rackscan-probe" --address "$grpc_address"
kill -TERM "$server_pid"
wait "$server_pid"
echo "demo: foundation server answered SERVING and stopped cleanly on SIGTERM"

if [ -x "$bin/rackscan-eval" ] && "$bin/rackscan-eval" --help | grep -q '^  sim '; then
  echo "demo: rendering 10 simulator frames into $out/sim"
  "$bin/rackscan-eval" sim --seed 7 --frames 10 --warehouse medium --dump "$out/sim" --json | tail -n 1
fi
