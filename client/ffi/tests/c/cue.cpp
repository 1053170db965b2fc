// Motion cueing from C++17 through sgp.hpp (run by tests/c_programs.rs, the
// in-process path also under valgrind): a lane change of N samples at
// SGP_CUE_RATE Hz cued through the daemon (sgp::Client::cue) or in-process
// (--local, sgp::Workspace::cue), the first sample with a reset. In the
// middle a sample with a NaN lateral force, which must be refused with
// `non_finite_input` and `cued` 0, and one a half step late, refused with
// `bad_time_step`: the stream then goes on. --dump FILE writes, per cued
// sample, the vehicle sample and the answer as the doubles' hex bits (t,
// f, w; then t, x, xd, xdd, tau, d, f_d, omega_d, kappa, condition) and
// status, cue flags, warnings, for the test to hold to sgp_core's cueing.
// Exits 0, or 1 naming what failed.
//
//   ./cue --platform FILE.toml (--service S | --local) [--n 400] [--dump FILE]
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>

#include "dump.hpp"
#include "sgp.hpp"

namespace {

using dump::bits;
using dump::put_hex;

int fail(const char* what, const sgp::Error& e) { return dump::fail("cue", what, e); }

/// The lane change of docs/cueing.md (fy = 3 sin(2 pi (t - 0.1) / 3 s) from 0.1 s, wz = fy / 20 m/s), gravity g.
sgp::VehicleSample lane_change(std::size_t k, double g) {
  const double pi = 3.14159265358979323846;
  sgp::VehicleSample v{};
  v.t = static_cast<double>(k) / SGP_CUE_RATE;
  v.f[2] = g;
  if (v.t >= 0.1) {
    v.f[1] = 3.0 * std::sin(2.0 * pi * (v.t - 0.1) / 3.0);
    v.w[2] = v.f[1] / 20.0;
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::string platform, service, dump;
  bool local = false;
  std::size_t n = 400;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    const char* next = i + 1 < argc ? argv[i + 1] : "";
    if (a == "--platform") platform = next, ++i;
    else if (a == "--service") service = next, ++i;
    else if (a == "--dump") dump = next, ++i;
    else if (a == "--n") n = std::strtoul(next, nullptr, 10), ++i;
    else if (a == "--local") local = true;
    else {
      std::fprintf(stderr, "cue: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  auto model = sgp::Model::load(platform);
  if (!model) return fail("the platform", model.error());
  auto ws = sgp::Workspace::make(*model);
  if (!ws) return fail("the workspace", ws.error());
  std::optional<sgp::Client> client;
  if (!local) {
    auto c = sgp::Client::connect(service);
    if (!c) return fail("connect", c.error());
    client.emplace(std::move(*c));
  }
  const std::uint64_t timeout = 5'000'000'000ull;
  auto cue = [&](const sgp::VehicleSample& v, bool reset) {
    return local ? ws->cue(v, reset) : client->cue(v, reset, timeout);
  };
  std::FILE* out = dump.empty() ? nullptr : std::fopen(dump.c_str(), "w");
  if (!dump.empty() && !out) {
    std::fprintf(stderr, "cue: cannot write %s\n", dump.c_str());
    return 1;
  }
  std::size_t governed = 0, violations = 0;
  for (std::size_t k = 0; k < n; ++k) {
    sgp::VehicleSample v = lane_change(k, 9.8);
    if (k == n / 2) {
      // Refused, the state kept: a NaN, then a sample half a step late.
      sgp::VehicleSample nan = v;
      nan.f[1] = std::nan("");
      auto a = cue(nan, false);
      if (!a) return fail("the NaN sample", a.error());
      if (a->cued != 0 || a->status != SGP_STATUS_NON_FINITE_INPUT || a->detail_index != 2) {
        std::fprintf(stderr, "cue: the NaN sample: cued %u, %s, detail %u\n", a->cued, sgp::status_str(a->status),
                     a->detail_index);
        return 1;
      }
      sgp::VehicleSample late = v;
      late.t += 0.5 / SGP_CUE_RATE;
      auto b = cue(late, false);
      if (!b) return fail("the late sample", b.error());
      if (b->cued != 0 || b->status != SGP_STATUS_BAD_TIME_STEP) {
        std::fprintf(stderr, "cue: the late sample: cued %u, %s\n", b->cued, sgp::status_str(b->status));
        return 1;
      }
    }
    auto a = cue(v, k == 0);
    if (!a) return fail("a sample", a.error());
    if (a->cued != 1) {
      std::fprintf(stderr, "cue: sample %zu refused: %s\n", k, sgp::status_str(a->status));
      return 1;
    }
    governed += (a->cue_flags & SGP_CUE_GOVERNED) != 0;
    violations += a->status != SGP_STATUS_OK || a->warnings != 0;
    if (out) {
      const double vin[7] = {v.t, v.f[0], v.f[1], v.f[2], v.w[0], v.w[1], v.w[2]};
      // The columns `sgp cue` writes, in its order.
      const std::pair<const double*, std::size_t> columns[] = {
          {vin, 7},     {&a->t, 1},   {a->x, 6},       {a->xd, 6},     {a->xdd, 6},
          {a->tau, 6},  {a->d, 6},    {a->f_d, 3},     {a->omega_d, 3}, {&a->kappa, 1},
          {&a->condition, 1},
      };
      for (const auto &[p, len] : columns) put_hex(out, p, len);
      std::fprintf(out, " %u %u %u\n", a->status, a->cue_flags, a->warnings);
    }
  }
  if (out) std::fclose(out);
  std::printf("cue: %zu samples cued (%s), %zu governed, %zu violations\n", n, local ? "in-process" : "daemon",
              governed, violations);
  return 0;
}
