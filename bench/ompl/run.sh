#!/usr/bin/env bash
# Side-by-side reference: builds and runs OMPL's RRT* (Debian's libompl-dev) on the labyrinth anchor
# scene, 20 seeds, and prints the figures runtime/benches/planning.rs prints for amc.
# Installs what it needs with apt; builds outside the repository (nothing here is a build output).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
scene="${1:-$here/../../../shared/bench/labyrinth_scene.json}"
build="${TMPDIR:-/tmp}/amc-ompl-bench"
mkdir -p "$build"

if ! pkg-config --exists ompl 2>/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends libompl-dev libeigen3-dev g++ pkg-config >/dev/null
fi
echo "OMPL $(pkg-config --modversion ompl)"

g++ -O2 -std=c++17 "$here/labyrinth_rrtstar.cpp" -o "$build/labyrinth_rrtstar" \
  $(pkg-config --cflags --libs ompl) -lboost_system -lboost_filesystem -lboost_serialization

# The scene as whitespace-separated numbers (see the program's header).
python3 - "$scene" > "$build/scene.txt" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(s["robot_radius"], s["range"], s["check_step"], s["goal_tolerance"])
print(*s["bounds"]["low"], *s["bounds"]["high"])
print(*s["start"])
print(*s["goal"])
print(len(s["obstacles"]))
for o in s["obstacles"]:
    print(*o["center"], *o["half_extents"])
PY
"$build/labyrinth_rrtstar" < "$build/scene.txt"
echo "analytic optimum: $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["optimal_length"])' "$scene") m"
