#!/usr/bin/env bash
# Consumer builds of the generated library, each from a clean folder:
#   1. build/libfivebar.a (make lib-static) + a C consumer linked against it
#   2. CMake: configure/build/install into a prefix, then a consumer via
#      pkg-config and via find_package(fivebar)
#   3. CMake add_subdirectory of the repository
#   4. g++ builds a C++ consumer of both precisions' headers
# Every consumer must print the same torques.  With --embedded it then runs
# `make embedded` and `make check-embedded` (needs the apt packages named by
# `make embedded-toolchain`).
#
# Usage: embedded/ci.sh [--embedded] [WORKDIR]   (default WORKDIR: a temp dir)
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)

run_embedded=0
if [ "${1:-}" = "--embedded" ]; then run_embedded=1; shift; fi
WORK=${1:-$(mktemp -d)}
mkdir -p "$WORK"
CC=${CC:-cc}
CXX=${CXX:-g++}
STRICT=$(python3 -m codegen.cbuild flags strict)  # the one flag list, codegen/cbuild.py
MAKE_ARGS=()
grep -q "embedded/embedded.mk" Makefile || MAKE_ARGS=(-f Makefile -f embedded/embedded.mk)

step() { echo "== $*"; }
same() {  # same <label> <file>: the file's output equals the first consumer's
    if ! cmp -s "$WORK/ref.txt" "$2"; then
        echo "FAIL: $1 printed"; cat "$2"; echo "expected"; cat "$WORK/ref.txt"; exit 1
    fi
    echo "ok: $1"
}

step "static library"
make -s "${MAKE_ARGS[@]}" lib-static
$CC $STRICT -Igenerated/fivebar examples/consumer/consumer.c build/libfivebar.a -lm -o "$WORK/consumer_static"
"$WORK/consumer_static" > "$WORK/ref.txt"
echo "ok: static library: $(cat "$WORK/ref.txt")"

if command -v cmake >/dev/null 2>&1; then
    step "CMake build + install"
    cmake -S "$REPO" -B "$WORK/cmake-build" -DCMAKE_BUILD_TYPE=Release >/dev/null
    cmake --build "$WORK/cmake-build" >/dev/null
    cmake --install "$WORK/cmake-build" --prefix "$WORK/prefix" >/dev/null

    if command -v pkg-config >/dev/null 2>&1; then
        step "pkg-config consumer"
        flags=$(PKG_CONFIG_PATH="$WORK/prefix/lib/pkgconfig" pkg-config --cflags --libs fivebar)
        # shellcheck disable=SC2086  # the flags are a word list
        $CC $STRICT examples/consumer/consumer.c $flags -o "$WORK/consumer_pc"
        "$WORK/consumer_pc" > "$WORK/pc.txt"
        same "pkg-config ($flags)" "$WORK/pc.txt"
    else
        echo "skip: pkg-config not installed"
    fi

    step "find_package consumer"
    cmake -S examples/consumer -B "$WORK/consumer-find" -DCMAKE_PREFIX_PATH="$WORK/prefix" >/dev/null
    cmake --build "$WORK/consumer-find" >/dev/null
    "$WORK/consumer-find/consumer" > "$WORK/find.txt"
    same "find_package(fivebar)" "$WORK/find.txt"

    step "add_subdirectory consumer"
    cmake -S examples/consumer -B "$WORK/consumer-sub" -DFIVEBAR_SOURCE_DIR="$REPO" >/dev/null
    cmake --build "$WORK/consumer-sub" >/dev/null
    "$WORK/consumer-sub/consumer" > "$WORK/sub.txt"
    same "add_subdirectory" "$WORK/sub.txt"
else
    echo "skip: cmake not installed (pkg-config, find_package and add_subdirectory builds need it)"
fi

step "C++ consumer"
$CXX -std=c++11 -O2 -Wall -Wextra -Werror -pedantic -Igenerated/fivebar examples/consumer_cpp.cpp build/libfivebar.a -lm \
    -o "$WORK/consumer_cpp"
"$WORK/consumer_cpp" | head -1 > "$WORK/cpp.txt"
same "g++ (C++11)" "$WORK/cpp.txt"

if [ "$run_embedded" = 1 ]; then
    step "make embedded + check-embedded"
    make "${MAKE_ARGS[@]}" embedded
    make "${MAKE_ARGS[@]}" check-embedded
fi
echo "all consumer builds passed"
