/*
 * What the C examples share: the monotonic clock in nanoseconds,
 * nearest-rank percentiles, and printing a failed call with the library's
 * message. Header-only (static functions).
 */
#ifndef SGP_EXAMPLES_TIMING_H
#define SGP_EXAMPLES_TIMING_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "sgp.h"

static inline int64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static inline int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return (x > y) - (x < y);
}

/* The nearest-rank percentile `p` (0 < p <= 100) of `n` sorted values. */
static inline uint64_t percentile(const uint64_t *sorted, size_t n, double p) {
  size_t rank = (size_t)(p / 100.0 * (double)n + 0.999999999);
  if (rank < 1) rank = 1;
  if (rank > n) rank = n;
  return sorted[rank - 1];
}

/* Prints "error: WHAT: <result text> (<last error>)" on stderr; returns 1. */
static inline int fail_sgp(const char *what, sgp_result r) {
  char msg[SGP_LAST_ERROR_CAPACITY + 1];
  sgp_last_error(msg, sizeof msg);
  fprintf(stderr, "error: %s: %s (%s)\n", what, sgp_result_str(r), msg);
  return 1;
}

#endif
