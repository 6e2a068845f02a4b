#!/usr/bin/env bash
# fenics-filament: set up (if needed) and run.
#   ./run.sh          set up .venv, run the built-in default scene -> results/default/
#   ./run.sh test     set up .venv, run the test suite (slow physics runs excluded)
#   ./run.sh test -m slow   ... extra arguments go to pytest
set -euo pipefail
cd "$(dirname "$0")"

find_python() {
  local candidates=(python3.12 python3.13)
  if command -v pyenv >/dev/null 2>&1; then
    local root; root=$(pyenv root)
    candidates+=("$root"/versions/3.12*/bin/python3.12 "$root"/versions/3.13*/bin/python3.13)
  fi
  candidates+=(python3)
  for py in "${candidates[@]}"; do
    if "$py" -c 'import sys; sys.exit(sys.version_info < (3, 12))' >/dev/null 2>&1; then
      echo "$py"; return 0
    fi
  done
  echo "run.sh: no Python >= 3.12 found" >&2; return 1
}

setup() {
  local stamp=.venv/.installed
  local want; want=$(sha256sum pyproject.toml | cut -d' ' -f1)
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then return 0; fi
  if [ ! -x .venv/bin/python ]; then
    local py; py=$(find_python)
    echo "run.sh: creating .venv with $py" >&2
    "$py" -m venv .venv
  fi
  .venv/bin/python -m pip install --quiet --upgrade pip
  # setuptools' editable install of this layout (forms/ mapped to fenics_filament.forms)
  # uses an import finder and says so in an information-only warning block; filter
  # exactly that message (pip passes PYTHONWARNINGS on to the build backend).
  PYTHONWARNINGS="ignore:Editable installation" .venv/bin/python -m pip install --quiet -e '.[test]'
  echo "$want" > "$stamp"
}

setup
if [ "${1:-}" = "test" ]; then
  shift
  exec .venv/bin/python -m pytest "$@"
fi
# The main job's own folder: a rerun replaces it (--resume continues it instead).
replace=--overwrite
for arg in "$@"; do
  if [ "$arg" = "--resume" ]; then replace=; fi
done
exec .venv/bin/fenics-filament run --out results/default $replace "$@"
