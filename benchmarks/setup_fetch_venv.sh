#!/usr/bin/env bash
# Creates .venv-fetch (repo root): gymnasium-robotics with a mujoco it runs on, for
# benchmarks/fetch_throughput.py. Separate from .venv because gymnasium-robotics 1.4.2 breaks on
# mujoco 4 and also on mujoco 3.17.0 (what "mujoco<4" resolves to: set_joint_qpos asserts on
# the joint type); mujoco 3.3.7 works.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
[ -x .venv-fetch/bin/python ] || "$PYTHON" -m venv .venv-fetch
.venv-fetch/bin/pip install -q "mujoco==3.3.7" "gymnasium-robotics==1.4.2" "gymnasium==1.4.0"
.venv-fetch/bin/python -c "import gymnasium_robotics, mujoco; print('mujoco', mujoco.__version__, 'gymnasium-robotics ok')"
