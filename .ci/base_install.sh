#!/usr/bin/env bash
# CI: the base install works (m2r_gym/extras.py). A fresh venv, `pip install .` without extras and not editable,
# then the commands that need no extra, run from outside the source tree; a command that needs one must exit
# with status 2 and one line on stderr naming the extra, no traceback (tests/test_extras.py checks the same
# in the dev venv with the libraries blocked). PYTHON: the interpreter for the venv (default python3).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export MUJOCO_GL=${MUJOCO_GL:-egl}

# a copy of the working tree, so that building the wheel writes nothing (build/, *.egg-info) into the repo
tar -C "$repo" --exclude=./.git --exclude=./.venv --exclude=./build --exclude=./dist --exclude='*.egg-info' \
    --exclude=__pycache__ -cf - . | (mkdir "$work/src" && tar -C "$work/src" -xf -)
"${PYTHON:-python3}" -m venv "$work/venv"
py=$work/venv/bin/python
m2r=$work/venv/bin/m2r
start=$SECONDS
"$py" -m pip install "$work/src" >"$work/pip.log" 2>&1 || { cat "$work/pip.log" >&2; exit 1; }
echo "pip install . (no extras): $((SECONDS - start)) s"
cd "$work"  # not the source tree: the installed package is what gets imported

"$py" - <<'EOF'
import sys
import time

start = time.perf_counter()
import m2r_gym

print(f"import m2r_gym: {time.perf_counter() - start:.2f} s (from {m2r_gym.__file__})")
assert "site-packages" in m2r_gym.__file__, "not the installed package"
EOF

"$m2r" sample --seed 1 --out a.json
"$m2r" show a.json --out a.png
"$m2r" export a.json --out a.xml
"$m2r" enumerate --max-n 3
"$m2r" dynamics a.json >dynamics.txt
head -n 5 dynamics.txt
"$py" - <<'EOF'
import gymnasium as gym
import numpy as np

import m2r_gym  # noqa: F401  (registers the envs)

env = gym.make("m2r_gym/Track-v0")
obs, _ = env.reset(seed=0)
env.action_space.seed(0)
for _ in range(20):
    obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
assert all(np.all(np.isfinite(v)) for v in obs.values()) and np.isfinite(reward)
print(f"Track-v0: 20 steps, last reward {reward:.4f}")
EOF

refuses() {  # refuses EXTRA ARGS...: `m2r ARGS` exits with 2, one line on stderr that names m2r_gym[EXTRA]
    local extra=$1 status=0
    shift
    "$m2r" "$@" >/dev/null 2>err.txt || status=$?
    if [[ $status -ne 2 || $(wc -l <err.txt) -ne 1 ]] || grep -q Traceback err.txt ||
        ! grep -qF "pip install 'm2r_gym[$extra]'" err.txt; then
        echo "FAIL: m2r $* exited with $status, stderr:" >&2
        cat err.txt >&2
        exit 1
    fi
    echo "m2r $*: exit 2: $(cat err.txt)"
}
refuses eval compare --out x
refuses eval gait a.json --budget 2
refuses eval tune pd --trials 1 --out t.yaml
refuses train bench policies --quick
echo "base install OK in $SECONDS s"
