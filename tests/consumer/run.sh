#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, builds tests/consumer against it with
# find_package(hetuavClient), starts hetuav-server and runs the toy simulator.
#   run.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
work=$(mktemp -d)
pid=""
trap '[[ -n "$pid" ]] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$src/tests/consumer" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/build" >/dev/null
"$work/prefix/bin/hetuav-server" --port 0 --port-file "$work/port" --policies "$work" \
  --no-access-log 2>"$work/server.log" &
pid=$!
for _ in $(seq 200); do [[ -f "$work/port" ]] && break; sleep 0.05; done
"$work/build/toy_sim" "http://127.0.0.1:$(cat "$work/port")"
