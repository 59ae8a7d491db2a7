# Ruleset of `spectral lint` (@stoplight/spectral-cli, pinned in package.json here), run from the repo root:
#   tools/npm/node_modules/.bin/spectral lint --ruleset tools/npm/spectral.yaml openapi.yaml
extends: ["spectral:oas"]
