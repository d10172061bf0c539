#!/usr/bin/env bash
# Regenerate constraints.txt: a fresh venv, the project with every extra at the newest releases pyproject.toml's
# ranges allow, then pip freeze. Run the whole test suite (and .ci/run) against the result before committing it.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=$(mktemp -d)/venv
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
# every extra but rl (it needs torch installed first, by hand: pyproject.toml); its block at the end of
# constraints.txt ("# --- the rl extra") is kept as written
extras=$(python3 -c "import tomllib; print(','.join(e for e in tomllib.load(open('pyproject.toml','rb'))['project']['optional-dependencies'] if e != 'rl'))")
"$venv/bin/python" -m pip install --quiet -e ".[${extras}]"
{
  sed -n '1,/^[^#]/p' constraints.txt | grep '^#'
  "$venv/bin/python" -m pip freeze --exclude-editable | grep -v '^-e'
  sed -n '/^# --- the rl extra/,$p' constraints.txt
} > constraints.txt.new
mv constraints.txt.new constraints.txt
echo "constraints.txt: $(grep -vc '^#' constraints.txt) pins from $venv"
