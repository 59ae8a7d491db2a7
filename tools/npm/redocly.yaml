# Config of `redocly lint` (@redocly/cli 1.34, pinned in package.json here), run from the repo root:
#   tools/npm/node_modules/.bin/redocly lint --config tools/npm/redocly.yaml openapi.yaml
extends:
  - recommended
# No usage reports to Redocly (the same as REDOCLY_TELEMETRY=off).
telemetry: off
