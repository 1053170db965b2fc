#!/usr/bin/env bash
# Installs libsgp, the C ABI of sgp (docs/c-api.md), under PREFIX:
#   PREFIX/lib/libsgp.so, PREFIX/lib/libsgp.a, PREFIX/include/sgp.h,
#   PREFIX/include/sgp.hpp, PREFIX/lib/pkgconfig/sgp.pc and sgp-static.pc
# after a release build (`cargo build --release -p sgp-ffi`). Then:
#   export PKG_CONFIG_PATH=PREFIX/lib/pkgconfig
#   cc main.c $(pkg-config --cflags --libs sgp)        # C, libsgp.so
#   cc main.c $(pkg-config --cflags --libs sgp-static) # C, libsgp.a (no libsgp.so at run time)
#   c++ -std=c++17 main.cpp $(pkg-config --cflags --libs sgp)   # C++ (sgp.hpp)
# The shared library is found at run time through the rpath sgp.pc adds.
#
# Usage: scripts/install-c.sh [--from DIR] PREFIX
#   --from DIR: install the libraries already built in DIR (for instance
#   target/debug) instead of building (the tests use it).
set -euo pipefail
cd "$(dirname "$0")/.."
from=""
if [ "${1:-}" = "--from" ]; then
  from=${2:?--from needs a directory}
  shift 2
fi
if [ $# -ne 1 ]; then
  echo "usage: scripts/install-c.sh [--from DIR] PREFIX" >&2
  exit 2
fi
prefix=$(realpath -m "$1")
if [ -z "$from" ]; then
  cargo build --release -p sgp-ffi --lib
  target=$(cargo metadata --format-version 1 --no-deps | grep -o '"target_directory":"[^"]*"' | cut -d'"' -f4)
  from="$target/release"
fi
for f in libsgp.a libsgp.so; do
  if [ ! -f "$from/$f" ]; then
    # `cargo test` builds the library only as a test's dependency (in
    # deps/, under another name): the libraries must be built as such.
    case "$(basename "$from")" in
      release) build="cargo build --release -p sgp-ffi --lib" ;;
      debug) build="cargo build -p sgp-ffi --lib" ;;
      *) build="cargo build --profile $(basename "$from") -p sgp-ffi --lib" ;;
    esac
    echo "error: $from/$f is missing: build it with \`$build\` (scripts/test.sh's \`cargo test\` does not leave it there), then run this again" >&2
    exit 1
  fi
done
version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -n 1)
install -d "$prefix/lib/pkgconfig" "$prefix/include"
install -m 0644 "$from/libsgp.a" "$prefix/lib/libsgp.a"
install -m 0755 "$from/libsgp.so" "$prefix/lib/libsgp.so"
install -m 0644 client/ffi/include/sgp.h client/ffi/include/sgp.hpp "$prefix/include/"
for pc in sgp sgp-static; do
  sed -e "s|@PREFIX@|$prefix|g" -e "s|@VERSION@|$version|g" "client/ffi/$pc.pc.in" >"$prefix/lib/pkgconfig/$pc.pc"
done
echo "installed libsgp $version under $prefix"
echo "  export PKG_CONFIG_PATH=$prefix/lib/pkgconfig"
echo "  cc main.c \$(pkg-config --cflags --libs sgp)         # libsgp.so"
echo "  cc main.c \$(pkg-config --cflags --libs sgp-static)  # libsgp.a"
