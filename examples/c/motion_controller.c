/*
 * A motion controller in C on libsgp (docs/c-api.md): plays reference case
 * N at a fixed rate (default 1 kHz) on absolute deadlines
 * (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to shortly before each
 * due time, then a spin to it), asks the daemon (or, with --local, the
 * in-process solver) for every cycle's answers, and checks each answer
 * bit for bit against an in-process solve of the same request. Prints the
 * late cycles and the round-trip percentiles. Exit codes as sgp's table
 * (SGP_EXIT_* in sgp.h, `sgp help`): 0 done, 2 bad usage or platform, 4 no
 * daemon or another runtime failure, 5 any wrong or lost answer.
 *
 *   cc -O2 motion_controller.c $(pkg-config --cflags --libs sgp) -o motion_controller
 *   ./motion_controller --service sgp/inverse-dynamics --case 1
 *
 * Flags: --service NAME, --case N (1..7), --local, --kind inverse|forward|fk,
 * --window W (1..64), --rate HZ, --cycles N, --wait spin|hybrid|event,
 * --platform NAME|FILE.toml, --timeout-ms T, --dump FILE (every answer, its
 * numbers as the hex bits of the doubles, for the tests), --help.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sgp.h"
#include "timing.h"

static const char USAGE[] =
    "usage: motion_controller [--service NAME] [--case N] [--local] [--kind inverse|forward|fk] [--window W]\n"
    "                         [--rate HZ] [--cycles N] [--wait spin|hybrid|event] [--platform NAME|FILE.toml]\n"
    "                         [--timeout-ms T] [--dump FILE]\n"
    "Plays reference case N (1..7, default 1) at --rate Hz (default 1000) for --cycles cycles (default 2000),\n"
    "asking the sgpd on --service (default sgp/inverse-dynamics; --local: the in-process solver) for a window\n"
    "of W samples (1..64, default 1) of the kind each cycle, and checks every answer against an in-process solve.\n"
    "Exit codes: 0 done, 2 bad usage or platform, 4 no daemon or another runtime failure, 5 a wrong or lost answer.\n";
/* Sleep to this long before a due time, then spin (the OS wakes late). */
#define SPIN_BEFORE_NS 200000LL

typedef struct {
  const char *service;
  const char *platform;
  const char *dump;
  unsigned case_number;
  uint32_t kind;
  size_t window;
  double rate;
  long cycles;
  uint32_t wait;
  long timeout_ms;
  int local;
} args_t;

static struct timespec to_timespec(int64_t ns) {
  struct timespec ts = {(time_t)(ns / 1000000000LL), (long)(ns % 1000000000LL)};
  return ts;
}

/* Sleeps until `due` - SPIN_BEFORE_NS on an absolute deadline, then spins to `due`. */
static void wait_until(int64_t due) {
  struct timespec wake = to_timespec(due - SPIN_BEFORE_NS);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, NULL) == EINTR) {
  }
  while (now_ns() < due) {
  }
}

static uint64_t bits(double v) {
  uint64_t b;
  memcpy(&b, &v, sizeof b);
  return b;
}

static void dump_vec(FILE *f, const double *v, size_t n) {
  for (size_t k = 0; k < n; ++k) fprintf(f, " %016" PRIx64, bits(v[k]));
}

/* One answer per line: cycle, sample, status, detail_index, iterations,
 * then t, a, b, c, lambda, condition, detail_value, extra as hex bits. */
static void dump_answer(FILE *f, long cycle, size_t j, const sgp_sample_out *o) {
  fprintf(f, "%ld %zu %" PRIu32 " %" PRIu32 " %" PRIu32, cycle, j, o->status, o->detail_index, o->iterations);
  dump_vec(f, &o->t, 1);
  dump_vec(f, o->a, 6);
  dump_vec(f, o->b, 6);
  dump_vec(f, o->c, 6);
  dump_vec(f, o->lambda, 18);
  dump_vec(f, &o->condition, 1);
  dump_vec(f, &o->detail_value, 1);
  dump_vec(f, &o->extra, 1);
  fputc('\n', f);
}

/* A named value of a flag. */
typedef struct {
  const char *name;
  uint32_t code;
} choice_t;

static const choice_t KINDS[] = {{"inverse", SGP_KIND_INVERSE}, {"forward", SGP_KIND_FORWARD}, {"fk", SGP_KIND_FK}};
static const choice_t WAITS[] = {{"spin", SGP_WAIT_SPIN}, {"hybrid", SGP_WAIT_HYBRID}, {"event", SGP_WAIT_EVENT}};

/* `*out` = the code of the one of the `n` `choices` named `v` (returns 0),
 * or an error naming `flag` and the choices (returns -1). */
static int choose(const char *flag, const char *v, const choice_t *choices, size_t n, uint32_t *out) {
  for (size_t k = 0; k < n; ++k) {
    if (strcmp(v, choices[k].name) == 0) {
      *out = choices[k].code;
      return 0;
    }
  }
  fprintf(stderr, "error: %s %s: not", flag, v);
  for (size_t k = 0; k < n; ++k) fprintf(stderr, "%s %s", k == 0 ? "" : k + 1 < n ? "," : " or", choices[k].name);
  fputc('\n', stderr);
  return -1;
}

static int parse_args(int argc, char **argv, args_t *a) {
  *a = (args_t){"sgp/inverse-dynamics", "tsai2000", NULL, 1, SGP_KIND_INVERSE, 1, 1000.0, 2000, SGP_WAIT_HYBRID,
                1000, 0};
  for (int i = 1; i < argc; ++i) {
    const char *flag = argv[i];
    if (strcmp(flag, "--help") == 0 || strcmp(flag, "-h") == 0) {
      fputs(USAGE, stdout);
      return 1;
    }
    if (strcmp(flag, "--local") == 0) {
      a->local = 1;
      continue;
    }
    if (i + 1 >= argc) {
      fprintf(stderr, "error: %s needs a value\n", flag);
      return -1;
    }
    const char *v = argv[++i];
    if (strcmp(flag, "--service") == 0) {
      a->service = v;
    } else if (strcmp(flag, "--platform") == 0) {
      a->platform = v;
    } else if (strcmp(flag, "--dump") == 0) {
      a->dump = v;
    } else if (strcmp(flag, "--case") == 0) {
      a->case_number = (unsigned)strtoul(v, NULL, 10);
    } else if (strcmp(flag, "--kind") == 0) {
      if (choose(flag, v, KINDS, 3, &a->kind) != 0) return -1;
    } else if (strcmp(flag, "--window") == 0) {
      a->window = (size_t)strtoul(v, NULL, 10);
    } else if (strcmp(flag, "--rate") == 0) {
      a->rate = strtod(v, NULL);
    } else if (strcmp(flag, "--cycles") == 0) {
      a->cycles = strtol(v, NULL, 10);
    } else if (strcmp(flag, "--timeout-ms") == 0) {
      a->timeout_ms = strtol(v, NULL, 10);
    } else if (strcmp(flag, "--wait") == 0) {
      if (choose(flag, v, WAITS, 3, &a->wait) != 0) return -1;
    } else {
      fprintf(stderr, "error: unknown argument %s\n%s", flag, USAGE);
      return -1;
    }
  }
  if (a->window < 1 || a->window > SGP_WINDOW || a->cycles < 1 || !(a->rate > 0.0 && a->rate <= 1e6) ||
      a->timeout_ms < 1) {
    fprintf(stderr, "error: --window 1..%d, --cycles >= 1, --rate in (0, 1e6], --timeout-ms >= 1\n", SGP_WINDOW);
    return -1;
  }
  return 0;
}

int main(int argc, char **argv) {
  args_t a;
  const int parsed = parse_args(argc, argv, &a);
  if (parsed != 0) return parsed > 0 ? SGP_EXIT_OK : SGP_EXIT_BAD_INPUT; /* --help, or bad usage */
  if (sgp_abi_version() != SGP_ABI_VERSION) {
    fprintf(stderr, "error: libsgp has ABI %u, this program's sgp.h %u\n", sgp_abi_version(), SGP_ABI_VERSION);
    return SGP_EXIT_RUNTIME;
  }
  int code = SGP_EXIT_RUNTIME;
  sgp_model *model = NULL;
  sgp_workspace *ws = NULL; /* the in-process solver: the --local path, and the check of every answer */
  sgp_client *client = NULL;
  sgp_sample_in *requests = NULL;
  uint64_t *rtt = NULL;
  FILE *dump = NULL;
  sgp_result r;

  /* Set-up: everything is allocated here; the loop allocates nothing. */
  if ((r = sgp_model_load(a.platform, &model)) != SGP_OK) {
    fail_sgp("platform", r);
    code = SGP_EXIT_BAD_INPUT;
    goto out;
  }
  if ((r = sgp_workspace_new(model, &ws)) != SGP_OK) {
    fail_sgp("workspace", r);
    goto out;
  }
  const double period = 1.0 / a.rate;
  const size_t n = (size_t)a.cycles * a.window;
  requests = calloc(n, sizeof *requests);
  rtt = calloc((size_t)a.cycles, sizeof *rtt);
  if (requests == NULL || rtt == NULL) {
    fprintf(stderr, "error: out of memory\n");
    goto out;
  }
  /* A window covers one period of trajectory time. */
  const double dt = period / (double)a.window;
  if ((r = sgp_case_requests(model, a.case_number, a.kind, dt, requests, n)) != SGP_OK) {
    fail_sgp("case", r);
    code = r == SGP_BAD_ARGUMENT ? SGP_EXIT_BAD_INPUT : SGP_EXIT_RUNTIME;
    goto out;
  }
  if (a.dump != NULL) {
    dump = fopen(a.dump, "w");
    if (dump == NULL) {
      perror(a.dump);
      goto out;
    }
    fprintf(dump, "# case %u kind %" PRIu32 " window %zu dt %016" PRIx64 "\n", a.case_number, a.kind, a.window,
            bits(dt));
  }
  sgp_workspace *check = NULL;
  if (!a.local) {
    sgp_client_options options;
    sgp_client_options_default(&options);
    options.wait = a.wait;
    options.require_platform = true; /* only a daemon that serves this platform */
    sgp_model_hash(model, options.platform_hash);
    if ((r = sgp_client_connect(a.service, &options, &client)) != SGP_OK) {
      fail_sgp("connect", r);
      goto out;
    }
    check = ws;
  }

  sgp_sample_out answers[SGP_WINDOW], expected[SGP_WINDOW];
  sgp_request req = {a.kind, 0, {0}};
  long late = 0, wrong = 0, lost = 0, not_ok = 0;
  int restart_fk = 0;
  const int64_t period_ns = (int64_t)(period * 1e9);
  const int64_t late_after = period_ns / 10 > 10000 ? period_ns / 10 : 10000;
  const uint64_t timeout_ns = (uint64_t)a.timeout_ms * 1000000ULL;
  printf("running: %ld cycles at %.0f Hz\n", a.cycles, a.rate);
  fflush(stdout);
  const int64_t start = now_ns() + 10000000LL;
  for (long k = 0; k < a.cycles; ++k) {
    const int64_t due = start + k * period_ns;
    if (now_ns() <= due) wait_until(due);
    const int64_t t0 = now_ns();
    late += (t0 - due) > late_after;
    const sgp_sample_in *window = &requests[(size_t)k * a.window];
    /* After a lost answer the daemon's warm start is unknown: both sides start cold. */
    req.flags = restart_fk && a.kind == SGP_KIND_FK ? SGP_FLAG_FK_COLD : 0;
    if (a.local) {
      r = sgp_workspace_solve(ws, &req, window, a.window, answers, SGP_WINDOW, NULL);
    } else {
      r = sgp_client_call(client, &req, window, a.window, timeout_ns, answers, SGP_WINDOW, NULL);
    }
    rtt[k] = (uint64_t)(now_ns() - t0);
    if (r == SGP_TIMEOUT) {
      ++lost;
      restart_fk = 1;
      continue;
    }
    if (r != SGP_OK) {
      fail_sgp(a.local ? "solve" : "call", r);
      goto out;
    }
    if (check != NULL) {
      if ((r = sgp_workspace_solve(check, &req, window, a.window, expected, SGP_WINDOW, NULL)) != SGP_OK) {
        fail_sgp("check", r);
        goto out;
      }
      if (memcmp(answers, expected, a.window * sizeof answers[0]) != 0) {
        if (wrong == 0) fprintf(stderr, "cycle %ld: an answer differs from the in-process solve\n", k);
        ++wrong;
      }
    }
    restart_fk = 0;
    for (size_t j = 0; j < a.window; ++j) {
      not_ok += answers[j].status != SGP_STATUS_OK;
      if (dump != NULL) dump_answer(dump, k, j, &answers[j]);
    }
  }

  qsort(rtt, (size_t)a.cycles, sizeof *rtt, cmp_u64);
  const size_t m = (size_t)a.cycles;
  printf("motion_controller (C): case %u, %s, kind %s, window %zu, %.0f Hz, %ld cycles\n", a.case_number,
         a.local ? "in-process" : a.service, sgp_kind_str(a.kind), a.window, a.rate, a.cycles);
  printf("  late cycles %ld, lost %ld, wrong %ld, samples not ok %ld\n", late, lost, wrong, not_ok);
  printf("  round trip (us): p50 %.2f p90 %.2f p99 %.2f p99.9 %.2f max %.2f\n", percentile(rtt, m, 50) / 1e3,
         percentile(rtt, m, 90) / 1e3, percentile(rtt, m, 99) / 1e3, percentile(rtt, m, 99.9) / 1e3,
         rtt[m - 1] / 1e3);
  code = (wrong > 0 || lost > 0) ? SGP_EXIT_WRONG_ANSWERS : SGP_EXIT_OK;
  if (code != 0) fprintf(stderr, "error: %ld wrong and %ld lost answers\n", wrong, lost);

out:
  if (dump != NULL && fclose(dump) != 0) code = SGP_EXIT_RUNTIME;
  free(rtt);
  free(requests);
  sgp_client_free(client);
  sgp_workspace_free(ws);
  sgp_model_free(model);
  return code;
}
