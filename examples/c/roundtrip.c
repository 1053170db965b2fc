/*
 * The C half of scripts/c-bench-report.sh: the C client's round trip,
 * measured as client/lib/examples/rust_roundtrip.rs measures the Rust
 * client's (closed loop, one inverse-dynamics sample of case 3 per request,
 * nearest-rank percentiles in microseconds), printed as the same JSON line;
 * or, with --local, the in-process call (sgp_workspace_solve, one sample)
 * timed in blocks as client/ffi/examples/local_bench.rs times the Rust call.
 *
 *   roundtrip --service S --requests 50000 --warmup 5000 --wait spin
 *   roundtrip --local --blocks 2000 --block 1000
 */
#define _POSIX_C_SOURCE 200809L
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sgp.h"
#include "timing.h"

#define CASE_SAMPLES 201

int main(int argc, char **argv) {
  const char *service = "sgp/inverse-dynamics", *wait_name = "spin";
  long requests = 50000, warmup = 5000, blocks = 2000, block = 1000;
  int local = 0;
  for (int i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--local") == 0) {
      local = 1;
    } else if (i + 1 < argc && strcmp(argv[i], "--service") == 0) {
      service = argv[++i];
    } else if (i + 1 < argc && strcmp(argv[i], "--wait") == 0) {
      wait_name = argv[++i];
    } else if (i + 1 < argc && strcmp(argv[i], "--requests") == 0) {
      requests = strtol(argv[++i], NULL, 10);
    } else if (i + 1 < argc && strcmp(argv[i], "--warmup") == 0) {
      warmup = strtol(argv[++i], NULL, 10);
    } else if (i + 1 < argc && strcmp(argv[i], "--blocks") == 0) {
      blocks = strtol(argv[++i], NULL, 10);
    } else if (i + 1 < argc && strcmp(argv[i], "--block") == 0) {
      block = strtol(argv[++i], NULL, 10);
    } else {
      fprintf(stderr,
              "error: unknown argument %s (--service S --requests N --warmup N --wait spin|hybrid|event | --local "
              "--blocks N --block N)\n",
              argv[i]);
      return 1;
    }
  }
  if (requests < 1 || warmup < 0 || blocks < 1 || block < 1) {
    fprintf(stderr, "error: --requests, --blocks and --block must be > 0\n");
    return 1;
  }
  sgp_model *model = NULL;
  sgp_result r = sgp_model_preset("tsai2000", &model);
  if (r != SGP_OK) return fail_sgp("platform", r);
  /* Case 3, 201 samples over its period, as the Rust side (Case::samples(201)). */
  sgp_sample_in samples[CASE_SAMPLES];
  const double step = (2.0 * 3.14159265358979323846 / 3.0) / (CASE_SAMPLES - 1);
  if ((r = sgp_case_requests(model, 3, SGP_KIND_INVERSE, step, samples, CASE_SAMPLES)) != SGP_OK) {
    return fail_sgp("case", r);
  }
  sgp_request req = {SGP_KIND_INVERSE, 0, {0}};
  sgp_sample_out out;

  if (local) {
    sgp_workspace *ws = NULL;
    if ((r = sgp_workspace_new(model, &ws)) != SGP_OK) return fail_sgp("workspace", r);
    uint64_t *per_call = calloc((size_t)blocks, sizeof *per_call);
    if (per_call == NULL) return 1;
    double check = 0.0;
    size_t k = 0;
    for (long b = -blocks / 10; b < blocks; ++b) { /* a tenth of warm-up blocks */
      const int64_t t0 = now_ns();
      for (long i = 0; i < block; ++i) {
        r = sgp_workspace_solve(ws, &req, &samples[k], 1, &out, 1, NULL);
        if (r != SGP_OK || out.status != 0) return fail_sgp("solve", r);
        check += out.a[5];
        k = (k + 1) % CASE_SAMPLES;
      }
      const int64_t t1 = now_ns();
      if (b >= 0) per_call[b] = (uint64_t)((t1 - t0) * 1000 / block); /* ps per call */
    }
    qsort(per_call, (size_t)blocks, sizeof *per_call, cmp_u64);
    printf("{\"client\": \"c\", \"path\": \"in-process\", \"calls\": %ld, \"p50_ns\": %.1f, \"p99_ns\": %.1f, "
           "\"check\": %.3f}\n",
           blocks * block, percentile(per_call, (size_t)blocks, 50) / 1e3,
           percentile(per_call, (size_t)blocks, 99) / 1e3, check);
    free(per_call);
    sgp_workspace_free(ws);
    sgp_model_free(model);
    return 0;
  }

  sgp_client_options options;
  sgp_client_options_default(&options);
  if (strcmp(wait_name, "spin") == 0) {
    options.wait = SGP_WAIT_SPIN;
  } else if (strcmp(wait_name, "hybrid") == 0) {
    options.wait = SGP_WAIT_HYBRID;
  } else if (strcmp(wait_name, "event") == 0) {
    options.wait = SGP_WAIT_EVENT;
  } else {
    fprintf(stderr, "error: --wait %s\n", wait_name);
    return 1;
  }
  sgp_client *client = NULL;
  if ((r = sgp_client_connect(service, &options, &client)) != SGP_OK) return fail_sgp("connect", r);
  uint64_t *rtt = calloc((size_t)requests, sizeof *rtt);
  uint64_t *service_ns = calloc((size_t)requests, sizeof *service_ns);
  if (rtt == NULL || service_ns == NULL) return 1;
  sgp_response_header h;
  const int64_t started = now_ns();
  for (long k = 0; k < warmup + requests; ++k) {
    const sgp_sample_in *s = &samples[k % CASE_SAMPLES];
    const int64_t t0 = now_ns();
    r = sgp_client_call(client, &req, s, 1, 1000000000ULL, &out, 1, &h);
    const int64_t t1 = now_ns();
    if (r != SGP_OK) return fail_sgp("call", r);
    if (out.status != 0) {
      fprintf(stderr, "error: sample %ld answered status %s\n", k, sgp_status_str(out.status));
      return 1;
    }
    if (k >= warmup) {
      rtt[k - warmup] = (uint64_t)(t1 - t0);
      service_ns[k - warmup] = h.service_ns;
    }
  }
  const double wall = (double)(now_ns() - started) / 1e9;
  const size_t n = (size_t)requests;
  qsort(rtt, n, sizeof *rtt, cmp_u64);
  qsort(service_ns, n, sizeof *service_ns, cmp_u64);
  printf("{\"client\": \"c\", \"wait\": \"%s\", \"requests\": %ld, \"p50\": %.3f, \"p90\": %.3f, \"p99\": %.3f, "
         "\"p99.9\": %.3f, \"max\": %.3f, \"service_p50\": %.3f, \"rate\": %.0f}\n",
         wait_name, requests, percentile(rtt, n, 50) / 1e3, percentile(rtt, n, 90) / 1e3,
         percentile(rtt, n, 99) / 1e3, percentile(rtt, n, 99.9) / 1e3, rtt[n - 1] / 1e3,
         percentile(service_ns, n, 50) / 1e3, (double)(warmup + requests) / wall);
  free(rtt);
  free(service_ns);
  sgp_client_free(client);
  sgp_model_free(model);
  return 0;
}
