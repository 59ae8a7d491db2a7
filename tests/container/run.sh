#!/usr/bin/env bash
# Builds the Dockerfile with podman and checks the image: it starts as a non-root user, its
# HEALTHCHECK command (hetuav-server --probe /readyz) passes, it answers /v1/precode, and SIGTERM
# stops it with exit code 0. Exits 77 (skipped) where podman cannot build or run containers
# from HETUAV_CONTAINER_BASE (default debian:bookworm-slim; scripts/fresh-check's header says how
# to make a local one without a registry), or unless HETUAV_CONTAINER_TEST=1 (the build takes
# several minutes).
set -euo pipefail
src=$1
base=${HETUAV_CONTAINER_BASE:-debian:bookworm-slim}
if [[ "${HETUAV_CONTAINER_TEST:-0}" != 1 ]]; then
  echo "container test skipped: set HETUAV_CONTAINER_TEST=1 to build and run the image"
  exit 77
fi
if ! command -v podman >/dev/null || ! podman --runtime runc run --rm --network none \
    "$base" true >/dev/null 2>&1; then
  echo "container test skipped: podman cannot run $base here (see scripts/fresh-check)"
  exit 77
fi
tag=localhost/hetuav:test
podman build --runtime runc --network host --build-arg BASE="$base" -t "$tag" "$src" >/dev/null
port=$((20000 + RANDOM % 20000))
name=hetuav-test-$$
trap 'podman --runtime runc rm -f "$name" >/dev/null 2>&1 || true' EXIT
podman --runtime runc run -d --name "$name" --network host -e HETUAV_PORT=$port \
  -e HETUAV_DRAIN_GRACE_MS=0 "$tag" >/dev/null
for _ in $(seq 100); do
  podman --runtime runc exec "$name" hetuav-server --port $port --probe /readyz && break
  sleep 0.1
done
user=$(podman --runtime runc exec "$name" id -un)
[[ "$user" == hetuav ]] || { echo "runs as $user, not hetuav"; exit 1; }
curl -sf -X POST "http://127.0.0.1:$port/v1/precode" -H 'Content-Type: application/json' \
  -d '{"uavs":[{"position_m":[100,100,100],"coverage_m":60,"capacity":2}],"gts":[{"position_m":[110,100,0]}],"options":{"method":"mrt"}}' \
  | grep -q '"status":"converged"'
podman --runtime runc stop -t 20 "$name" >/dev/null
code=$(podman inspect "$name" --format '{{.State.ExitCode}}')
[[ "$code" == 0 ]] || { echo "exit code $code after SIGTERM"; exit 1; }
echo "container: non-root, healthy, answered /v1/precode, exited 0 on SIGTERM"
