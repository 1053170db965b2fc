/*
 * Malformed input through the C API, from C (run by tests/c_programs.rs,
 * also under valgrind): a bad platform TOML and a bad path name the key
 * and the file, NULL pointers and bad lengths are result codes, NaN
 * samples get their status, no daemon is SGP_NO_DAEMON within the connect
 * timeout, and a panic is SGP_PANIC. Prints "malformed: ok" and exits 0,
 * or names the first check that failed and exits 1.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sgp.h"

static int failures = 0;

#define CHECK(cond, ...)                                   \
  do {                                                     \
    if (!(cond)) {                                         \
      fprintf(stderr, "%s:%d: %s: ", __FILE__, __LINE__, #cond); \
      fprintf(stderr, __VA_ARGS__);                        \
      fputc('\n', stderr);                                 \
      ++failures;                                          \
    }                                                      \
  } while (0)

static const char *last(void) {
  static char msg[SGP_LAST_ERROR_CAPACITY + 1];
  sgp_last_error(msg, sizeof msg);
  return msg;
}

static const char BAD_TOML[] =
    "name = \"bad\"\n"
    "gravity = 9.8\n"
    "[platform]\n"
    "mass = 1.0\n"
    "inertia = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
    "[limb]\n"
    "cylinder_mass = 1.0\n"
    "cylinder_com = 0.1\n"
    "cylinder_inertia = [0.1, 0.1, 0.0]\n"
    "piston_mass = \"heavy\"\n";

int main(void) {
  sgp_model *model = NULL;
  sgp_result r = sgp_model_from_toml(BAD_TOML, "bad.toml", &model);
  CHECK(r == SGP_PLATFORM_SYNTAX, "%s", sgp_result_str(r));
  CHECK(model == NULL, "a failed load leaves NULL");
  CHECK(strstr(last(), "bad.toml:10") != NULL && strstr(last(), "piston_mass") != NULL, "%s", last());

  r = sgp_model_from_file("/nonexistent/platform.toml", &model);
  CHECK(r == SGP_PLATFORM_READ, "%s", sgp_result_str(r));
  CHECK(strstr(last(), "/nonexistent/platform.toml") != NULL, "%s", last());

  r = sgp_model_load(NULL, &model);
  CHECK(r == SGP_NULL_ARGUMENT, "%s", sgp_result_str(r));
  CHECK(strstr(last(), "`arg` is NULL") != NULL, "%s", last());

  r = sgp_model_preset("tsai2000", &model);
  CHECK(r == SGP_OK && model != NULL, "%s", last());
  sgp_workspace *ws = NULL;
  r = sgp_workspace_new(model, &ws);
  CHECK(r == SGP_OK, "%s", last());

  /* NaN samples: statuses, not errors; the detail is the column. */
  sgp_sample_in in[3];
  r = sgp_case_requests(model, 1, SGP_KIND_INVERSE, 0.01, in, 3);
  CHECK(r == SGP_OK, "%s", last());
  in[1].a[2] = NAN;
  sgp_sample_out out[3];
  sgp_request req = {SGP_KIND_INVERSE, 0, {0}};
  r = sgp_workspace_solve(ws, &req, in, 3, out, 3, NULL);
  CHECK(r == SGP_OK, "%s", last());
  CHECK(out[0].status == SGP_STATUS_OK && out[2].status == SGP_STATUS_OK, "%u %u", out[0].status, out[2].status);
  CHECK(out[1].status == SGP_STATUS_NON_FINITE_INPUT, "%s", sgp_status_str(out[1].status));
  CHECK(out[1].detail_index == 3, "detail_index %u (column of a[2])", out[1].detail_index);
  CHECK(strcmp(sgp_status_str(out[1].status), "non_finite_input") == 0, "%s", sgp_status_str(out[1].status));

  /* Lengths, NULLs, kinds. */
  r = sgp_workspace_solve(ws, &req, in, 0, out, 3, NULL);
  CHECK(r == SGP_BAD_LENGTH, "%s", sgp_result_str(r));
  r = sgp_workspace_solve(ws, &req, in, 3, out, 2, NULL);
  CHECK(r == SGP_BAD_LENGTH, "%s", sgp_result_str(r));
  r = sgp_workspace_solve(ws, &req, in, SGP_WINDOW + 1, out, SGP_WINDOW + 1, NULL);
  CHECK(r == SGP_BAD_LENGTH, "%s", sgp_result_str(r));
  r = sgp_workspace_solve(NULL, &req, in, 1, out, 1, NULL);
  CHECK(r == SGP_NULL_ARGUMENT, "%s", sgp_result_str(r));
  r = sgp_workspace_solve(ws, &req, NULL, 1, out, 1, NULL);
  CHECK(r == SGP_NULL_ARGUMENT, "%s", sgp_result_str(r));
  sgp_request bad = {42, 0, {0}};
  r = sgp_workspace_solve(ws, &bad, in, 1, out, 1, NULL);
  CHECK(r == SGP_BAD_ARGUMENT && strstr(last(), "kind 42") != NULL, "%s", last());

  /* No daemon: reported within the connect timeout. */
  sgp_client_options options;
  sgp_client_options_default(&options);
  options.connect_timeout_ns = 100000000; /* 100 ms */
  sgp_client *client = NULL;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  r = sgp_client_connect("sgp-test/no-daemon-here", &options, &client);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  double waited = (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec) / 1e9;
  CHECK(r == SGP_NO_DAEMON && client == NULL, "%s: %s", sgp_result_str(r), last());
  /* The timeout runs from the client's node being made: under valgrind on a
     loaded 2-core machine that alone can take a second or more. */
  CHECK(waited >= 0.1 && waited < 5.0, "waited %.3f s", waited);

  /* A panic inside the library is a result code. */
  sgp_debug_inject_panic(true);
  r = sgp_workspace_solve(ws, &req, in, 1, out, 1, NULL);
  sgp_debug_inject_panic(false);
  CHECK(r == SGP_PANIC && strstr(last(), "panic inside libsgp") != NULL, "%s", last());
  r = sgp_workspace_solve(ws, &req, in, 1, out, 1, NULL);
  CHECK(r == SGP_OK, "%s", last());

  CHECK(strcmp(sgp_result_str(SGP_DAEMON_GONE), "the daemon is gone") == 0, "%s", sgp_result_str(SGP_DAEMON_GONE));
  CHECK(sgp_abi_version() == SGP_ABI_VERSION, "ABI %u", sgp_abi_version());

  sgp_workspace_free(ws);
  sgp_model_free(model);
  if (failures != 0) {
    fprintf(stderr, "malformed: %d checks failed\n", failures);
    return 1;
  }
  printf("malformed: ok\n");
  return 0;
}
