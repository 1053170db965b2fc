// The motion controller of examples/c/motion_controller.c in C++17 through
// sgp.hpp (RAII handles, sgp::Expected results, std::array windows): plays
// reference case N at a fixed rate on absolute deadlines
// (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME), then a spin), through
// the daemon or (--local) in-process, checks every answer bit for bit
// against an in-process solve, prints the late cycles and the round-trip
// percentiles; exits 5 on any wrong or lost answer, 1 on another error.
//
//   c++ -std=c++17 -O2 motion_controller.cpp $(pkg-config --cflags --libs sgp) -o motion_controller_cpp
//
// Flags: as the C example (--service, --case, --local, --kind, --rate,
// --cycles, --wait, --platform, --timeout-ms, --dump); windows of a fixed
// size (kWindow) as std::array.
#include <time.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sgp.hpp"

namespace {

constexpr int kWrongAnswers = 5;
constexpr std::int64_t kSpinBeforeNs = 200000;
/// Samples per request: a compile-time window, as std::array.
constexpr std::size_t kWindow = 1;

struct Args {
  std::string service = "sgp/inverse-dynamics";
  std::string platform = "tsai2000";
  std::string dump;
  unsigned case_number = 1;
  sgp_kind kind = SGP_KIND_INVERSE;
  double rate = 1000.0;
  long cycles = 2000;
  std::uint32_t wait = SGP_WAIT_HYBRID;
  long timeout_ms = 1000;
  bool local = false;
};

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void wait_until(std::int64_t due) {
  const std::int64_t wake_ns = due - kSpinBeforeNs;
  timespec wake{static_cast<time_t>(wake_ns / 1000000000LL), static_cast<long>(wake_ns % 1000000000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr) == EINTR) {
  }
  while (now_ns() < due) {
  }
}

std::uint64_t percentile(const std::vector<std::uint64_t>& sorted, double p) {
  auto rank = static_cast<std::size_t>(p / 100.0 * static_cast<double>(sorted.size()) + 0.999999999);
  rank = std::clamp<std::size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

void dump_answer(std::FILE* f, long cycle, std::size_t j, const sgp::SampleOut& o) {
  std::fprintf(f, "%ld %zu %" PRIu32 " %" PRIu32 " %" PRIu32, cycle, j, o.status, o.detail_index, o.iterations);
  auto vec = [f](const double* v, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) std::fprintf(f, " %016" PRIx64, bits(v[k]));
  };
  vec(&o.t, 1);
  vec(o.a, 6);
  vec(o.b, 6);
  vec(o.c, 6);
  vec(o.lambda, 18);
  vec(&o.condition, 1);
  vec(&o.detail_value, 1);
  vec(&o.extra, 1);
  std::fputc('\n', f);
}

const std::pair<const char*, sgp_kind> kKinds[] = {
    {"inverse", SGP_KIND_INVERSE}, {"forward", SGP_KIND_FORWARD}, {"fk", SGP_KIND_FK}};
const std::pair<const char*, std::uint32_t> kWaits[] = {
    {"spin", SGP_WAIT_SPIN}, {"hybrid", SGP_WAIT_HYBRID}, {"event", SGP_WAIT_EVENT}};

// `out` = the value of the one of `choices` named `v` (true), or an error
// naming `flag` and the choices (false).
template <typename T, std::size_t N>
bool choose(const std::string& flag, const std::string& v, const std::pair<const char*, T> (&choices)[N], T& out) {
  for (const auto& [name, value] : choices) {
    if (v == name) {
      out = value;
      return true;
    }
  }
  std::string names;
  for (std::size_t k = 0; k < N; ++k) names += std::string(k == 0 ? "" : k + 1 < N ? ", " : " or ") + choices[k].first;
  std::fprintf(stderr, "error: %s %s: not %s\n", flag.c_str(), v.c_str(), names.c_str());
  return false;
}

bool parse_args(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    if (flag == "--local") {
      a.local = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "error: %s needs a value\n", flag.c_str());
      return false;
    }
    std::string v = argv[++i];
    if (flag == "--service") {
      a.service = v;
    } else if (flag == "--platform") {
      a.platform = v;
    } else if (flag == "--dump") {
      a.dump = v;
    } else if (flag == "--case") {
      a.case_number = static_cast<unsigned>(std::stoul(v));
    } else if (flag == "--kind") {
      if (!choose(flag, v, kKinds, a.kind)) return false;
    } else if (flag == "--rate") {
      a.rate = std::stod(v);
    } else if (flag == "--cycles") {
      a.cycles = std::stol(v);
    } else if (flag == "--timeout-ms") {
      a.timeout_ms = std::stol(v);
    } else if (flag == "--wait") {
      if (!choose(flag, v, kWaits, a.wait)) return false;
    } else {
      std::fprintf(stderr, "error: unknown argument %s\n", flag.c_str());
      return false;
    }
  }
  if (a.cycles < 1 || !(a.rate > 0.0 && a.rate <= 1e6) || a.timeout_ms < 1) {
    std::fprintf(stderr, "error: --cycles >= 1, --rate in (0, 1e6], --timeout-ms >= 1\n");
    return false;
  }
  return true;
}

int fail(const char* what, const sgp::Error& e) {
  std::fprintf(stderr, "error: %s: %s\n", what, e.message().c_str());
  return 1;
}

int run(const Args& a) {
  auto model = sgp::Model::load(a.platform);
  if (!model) return fail("platform", model.error());
  auto ws = sgp::Workspace::make(*model);
  if (!ws) return fail("workspace", ws.error());
  const double period = 1.0 / a.rate;
  const double dt = period / static_cast<double>(kWindow);
  std::vector<sgp::SampleIn> requests(static_cast<std::size_t>(a.cycles) * kWindow);
  sgp_result r = sgp_case_requests(model->get(), a.case_number, a.kind, dt, requests.data(), requests.size());
  if (r != SGP_OK) return fail("case", sgp::Error::last(r));
  std::FILE* dump = nullptr;
  if (!a.dump.empty()) {
    dump = std::fopen(a.dump.c_str(), "w");
    if (dump == nullptr) {
      std::perror(a.dump.c_str());
      return 1;
    }
    std::fprintf(dump, "# case %u kind %u window %zu dt %016" PRIx64 "\n", a.case_number,
                 static_cast<unsigned>(a.kind), kWindow, bits(dt));
  }
  std::optional<sgp::Client> client;
  if (!a.local) {
    sgp::ClientOptions options = sgp::require(*model);
    options.wait = a.wait;
    auto c = sgp::Client::connect(a.service, options);
    if (!c) return fail("connect", c.error());
    client.emplace(std::move(c).value());
  }

  std::vector<std::uint64_t> rtt(static_cast<std::size_t>(a.cycles));
  std::array<sgp::SampleOut, kWindow> answers{}, expected{};
  long late = 0, wrong = 0, lost = 0, not_ok = 0;
  bool restart_fk = false;
  const auto period_ns = static_cast<std::int64_t>(period * 1e9);
  const std::int64_t late_after = std::max<std::int64_t>(period_ns / 10, 10000);
  const std::uint64_t timeout_ns = static_cast<std::uint64_t>(a.timeout_ms) * 1000000ULL;
  std::printf("running: %ld cycles at %.0f Hz\n", a.cycles, a.rate);
  std::fflush(stdout);
  const std::int64_t start = now_ns() + 10000000LL;
  for (long k = 0; k < a.cycles; ++k) {
    const std::int64_t due = start + k * period_ns;
    if (now_ns() <= due) wait_until(due);
    const std::int64_t t0 = now_ns();
    late += (t0 - due) > late_after;
    std::array<sgp::SampleIn, kWindow> window;
    std::copy_n(requests.begin() + k * static_cast<long>(kWindow), kWindow, window.begin());
    const sgp::Request req = sgp::request(a.kind, restart_fk && a.kind == SGP_KIND_FK ? SGP_FLAG_FK_COLD : 0);
    sgp::Expected<void> done = a.local ? ws->solve(req, window, answers) : client->call(req, window, timeout_ns, answers);
    rtt[static_cast<std::size_t>(k)] = static_cast<std::uint64_t>(now_ns() - t0);
    if (done.code() == SGP_TIMEOUT) {
      ++lost;
      restart_fk = true;
      continue;
    }
    if (!done) {
      if (dump != nullptr) std::fclose(dump);
      return fail(a.local ? "solve" : "call", done.error());
    }
    if (!a.local) {
      auto checked = ws->solve(req, window, expected);
      if (!checked) return fail("check", checked.error());
      if (std::memcmp(answers.data(), expected.data(), sizeof answers) != 0) {
        if (wrong == 0) std::fprintf(stderr, "cycle %ld: an answer differs from the in-process solve\n", k);
        ++wrong;
      }
    }
    restart_fk = false;
    for (std::size_t j = 0; j < kWindow; ++j) {
      not_ok += answers[j].status != SGP_STATUS_OK;
      if (dump != nullptr) dump_answer(dump, k, j, answers[j]);
    }
  }
  if (dump != nullptr && std::fclose(dump) != 0) return 1;

  std::sort(rtt.begin(), rtt.end());
  std::printf("motion_controller (C++): case %u, %s, kind %s, window %zu, %.0f Hz, %ld cycles\n", a.case_number,
              a.local ? "in-process" : a.service.c_str(), sgp_kind_str(a.kind), kWindow, a.rate, a.cycles);
  std::printf("  late cycles %ld, lost %ld, wrong %ld, samples not ok %ld\n", late, lost, wrong, not_ok);
  std::printf("  round trip (us): p50 %.2f p90 %.2f p99 %.2f p99.9 %.2f max %.2f\n", percentile(rtt, 50) / 1e3,
              percentile(rtt, 90) / 1e3, percentile(rtt, 99) / 1e3, percentile(rtt, 99.9) / 1e3, rtt.back() / 1e3);
  if (wrong > 0 || lost > 0) {
    std::fprintf(stderr, "error: %ld wrong and %ld lost answers\n", wrong, lost);
    return kWrongAnswers;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse_args(argc, argv, a)) return 1;
  return run(a);
}
