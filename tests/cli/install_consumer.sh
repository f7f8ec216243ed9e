#!/usr/bin/env bash
# `cmake --install` into a temporary prefix gives the tuner command, the runtime headers and
# libraries, the CMake package gain_tuner (gain_tuner::runtime) and the pkg-config module
# gain_tuner_runtime; neither names a dependency beyond Eigen and nlohmann-json. A separate
# project (tests/consumer) built with find_package, and the same source built with pkg-config,
# load a gains.json of the installed tuner and print the same torques.
set -euo pipefail
TUNER=$1
SRC=$2
BUILD=$(cd "$(dirname "$TUNER")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
prefix="$tmp/prefix"
cmake --install "$BUILD" --prefix "$prefix" > "$tmp/install.log"
for f in bin/tuner include/controllers/runtime.hpp include/plant/model.hpp \
         include/common/random.hpp share/doc/gain_tuner/LICENSE; do
  test -e "$prefix/$f" || { echo "not installed: $f" >&2; exit 1; }
done
config=$(find "$prefix" -name gain_tunerConfig.cmake)
pc=$(find "$prefix" -name gain_tuner_runtime.pc)
test -n "$config" && test -n "$pc"
if grep -i -E 'ceres|nlopt|tbb|cli11|httplib|gtest|sqlite' "$(dirname "$config")"/*.cmake "$pc"; then
  echo "the runtime package names a dependency beyond Eigen and nlohmann-json" >&2
  exit 1
fi
# A gain file from the installed command (a short run of the quick start).
"$prefix/bin/tuner" run "$SRC/jobs/examples/quickstart.json" --budget 30 --out "$tmp/runs" > /dev/null 2>&1
gains=$(ls "$tmp"/runs/quickstart/[0-9]*/gains.json)
# find_package consumer.
cmake -S "$SRC/tests/consumer" -B "$tmp/cmake-build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$tmp/configure.log"
cmake --build "$tmp/cmake-build" > "$tmp/build.log"
a=$("$tmp/cmake-build/consumer" "$gains")
# pkg-config consumer of the same source.
PKG_CONFIG_PATH="$(dirname "$pc")" g++ -O2 -Wall -Wextra -Werror "$SRC/tests/consumer/main.cpp" \
  $(PKG_CONFIG_PATH="$(dirname "$pc")" pkg-config --cflags --libs gain_tuner_runtime) \
  -o "$tmp/consumer-pc"
b=$("$tmp/consumer-pc" "$gains")
python3 - "$a" "$b" <<'PY'
import math, sys
a = [float(v) for v in sys.argv[1].split()]
b = [float(v) for v in sys.argv[2].split()]
assert len(a) == 5 and all(math.isfinite(v) for v in a), a
assert a == b, (a, b)
print("installed runtime: find_package and pkg-config consumers agree:", a)
PY
