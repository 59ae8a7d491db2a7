#!/usr/bin/env bash
# Inside a bare Debian 12 container (scripts/fresh-check): what a new user does. Adds git, clones
# the repository mounted at /origin, runs `scripts/run --port $PORT` until /readyz answers, runs
# the README's curl block against it, stops it, then runs `scripts/test $TEST_ARGS`. Each step's
# time goes to /logs/times; its output to /logs/<step>.log.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
logs=/logs
step() { echo "fresh-check: $*" | tee -a "$logs/times"; }

start=$SECONDS
apt-get update -q >"$logs/git.log" 2>&1
apt-get install -y -q --no-install-recommends git >>"$logs/git.log" 2>&1
git config --global --add safe.directory '*'
git clone -q --no-hardlinks /origin /root/hetuav
cd /root/hetuav
step "git installed and $(git log -1 --format=%h) cloned in $((SECONDS - start)) s"

start=$SECONDS
scripts/run --port "$PORT" >"$logs/run.log" 2>&1 &
server=$!
until curl -sf "http://127.0.0.1:$PORT/readyz" >/dev/null 2>&1; do
  if ! kill -0 "$server" 2>/dev/null; then
    step "scripts/run exited before /readyz answered (run.log):"
    tail -30 "$logs/run.log"
    exit 1
  fi
  if ((SECONDS - start > 1800)); then
    step "scripts/run did not serve within 30 minutes"
    exit 1
  fi
  sleep 2
done
step "scripts/run --port $PORT: first /readyz after $((SECONDS - start)) s"

status=0
if /usr/bin/python3 scripts/py/readme_examples.py README.md "http://127.0.0.1:$PORT" \
    >"$logs/readme.log" 2>&1; then
  step "README curl block: $(tail -1 "$logs/readme.log")"
else
  step "README curl block FAILED:"
  cat "$logs/readme.log"
  status=1
fi
kill -TERM "$server"
code=0
wait "$server" || code=$?
step "scripts/run exited $code after SIGTERM"
((code == 0)) || status=1

start=$SECONDS
set -f  # TEST_ARGS splits into words; a ctest pattern such as 'S2dc.*' must not glob
# shellcheck disable=SC2086
if scripts/test ${TEST_ARGS:-} >"$logs/test.log" 2>&1; then
  step "scripts/test passed in $((SECONDS - start)) s"
else
  step "scripts/test FAILED after $((SECONDS - start)) s"
  status=1
fi
grep -E "tests passed|tests failed|scripts/test: " "$logs/test.log" | sed 's/^/fresh-check:   /' \
  | tee -a "$logs/times"
grep -E "^\s+[0-9]+ - .*\((Failed|Timeout|SEGFAULT|Subprocess aborted)\)" "$logs/test.log" \
  | sed 's/^/fresh-check:   /' | tee -a "$logs/times" || true
exit $status
