// What the C++ test programs (cue.cpp, retime.cpp) share: a double's bits,
// numbers written as those bits in hex for tests/c_programs.rs to hold bit
// for bit to sgp_core, and one way to report a failed call.
#pragma once

#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "sgp.hpp"

namespace dump {

/// The bits of `v` (IEEE 754 binary64).
inline std::uint64_t bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

/// Writes " %016x" of each of `v[0..n)`'s bits to `f`.
inline void put_hex(std::FILE* f, const double* v, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) std::fprintf(f, " %016" PRIx64, bits(v[k]));
}

/// Prints "PROGRAM: WHAT: message (code)" on stderr; returns the exit code 1.
inline int fail(const char* program, const char* what, const sgp::Error& e) {
  std::fprintf(stderr, "%s: %s: %s (%s)\n", program, what, e.message().c_str(), sgp_result_str(e.code()));
  return 1;
}

}  // namespace dump
