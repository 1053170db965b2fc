// The retime API from C++17 through sgp.hpp (run by tests/c_programs.rs,
// also under valgrind): the time-optimal motion of reference case N on
// tsai2000 under a force and a speed limit, as a motion planner would ask
// for it. Prints the duration (decimal and the double's bits in hex), the
// samples, the rounds and the peaks; --dump FILE writes every sample's
// numbers as the doubles' hex bits (t, x, xd, xdd, tau, d_dot; then
// interval, binding, limb) for the test to hold to sgp_core::retime. Then
// the failures the planner must handle: a grid too small, no limit, a path
// through a singular pose (its grid point and solver status), a waypoint
// that goes back in time (its row). Exits 0, or 1 naming what failed.
//
//   c++ -std=c++17 retime.cpp $(pkg-config --cflags --libs sgp) -o retime
//   ./retime --case 1 --force-max 40 --speed-max 1 [--grid 1000] [--dt 0.001] [--dump FILE]
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "dump.hpp"
#include "sgp.hpp"

namespace {

using dump::bits;
using dump::put_hex;

int fail(const char* what, const sgp::Error& e) { return dump::fail("retime", what, e); }

/// The failures a planner handles, each with its code and details.
int failures(const sgp::Model& model, const sgp::RetimeLimits& limits) {
  auto small = sgp::Retime::make(model, 1);
  if (small || small.code() != SGP_RETIME_GRID_TOO_SMALL) {
    std::fprintf(stderr, "retime: a grid of 1 point: code %d\n", static_cast<int>(small.code()));
    return 1;
  }
  // 1001 points: one lands within the singular pose's neighbourhood (as in shared/core/tests/retime.rs).
  auto rt = sgp::Retime::make(model, 1001);
  if (!rt) return fail("grid 1001", rt.error());
  auto case1 = sgp::Path::from_case(1);
  if (!case1) return fail("case 1", case1.error());
  auto none = rt->run(*case1, sgp::RetimeLimits{});
  if (none || none.code() != SGP_RETIME_NO_LIMITS) {
    std::fprintf(stderr, "retime: no limits: code %d\n", static_cast<int>(none.code()));
    return 1;
  }
  // tsai2000 is singular at z = 0.4 m: a straight line through it.
  std::vector<sgp::Waypoint> line{{0.0, {0.0, 0.0, 0.3, 0.0, 0.0, 0.0}}, {1.0, {0.0, 0.0, 0.5, 0.0, 0.0, 0.0}}};
  auto singular = sgp::Path::from_waypoints(line);
  if (!singular) return fail("the line", singular.error());
  sgp::RetimeReport report{};
  auto pose = rt->run(*singular, limits, SGP_RETIME_DT, &report);
  if (pose || pose.code() != SGP_RETIME_POSE || report.failure.status != SGP_STATUS_SINGULAR_POSE ||
      report.failure.index == 0) {
    std::fprintf(stderr, "retime: singular pose: code %d, status %u, index %" PRIu64 "\n",
                 static_cast<int>(pose.code()), report.failure.status, report.failure.index);
    return 1;
  }
  std::printf("singular: %s\n", pose.error().message().c_str());
  line.push_back({0.5, {0.0, 0.0, 0.6, 0.0, 0.0, 0.0}});
  std::size_t row = 0;
  auto back = sgp::Path::from_waypoints(line, &row);
  if (back || back.code() != SGP_PATH_INVALID || row != 3) {
    std::fprintf(stderr, "retime: a waypoint back in time: code %d, row %zu\n", static_cast<int>(back.code()), row);
    return 1;
  }
  std::printf("back in time: %s\n", back.error().message().c_str());
  auto empty = sgp::Path::from_samples({});
  if (empty || empty.code() != SGP_PATH_INVALID) {
    std::fprintf(stderr, "retime: no samples: code %d\n", static_cast<int>(empty.code()));
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  unsigned case_number = 1;
  double force_max = 40.0, speed_max = 1.0, dt = SGP_RETIME_DT;
  std::size_t grid = SGP_RETIME_GRID;
  std::string dump;
  for (int k = 1; k + 1 < argc; k += 2) {
    std::string flag = argv[k];
    const char* v = argv[k + 1];
    if (flag == "--case") {
      case_number = static_cast<unsigned>(std::strtoul(v, nullptr, 10));
    } else if (flag == "--force-max") {
      force_max = std::strtod(v, nullptr);
    } else if (flag == "--speed-max") {
      speed_max = std::strtod(v, nullptr);
    } else if (flag == "--grid") {
      grid = std::strtoul(v, nullptr, 10);
    } else if (flag == "--dt") {
      dt = std::strtod(v, nullptr);
    } else if (flag == "--dump") {
      dump = v;
    } else {
      std::fprintf(stderr, "retime: unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  auto model = sgp::Model::preset("tsai2000");
  if (!model) return fail("tsai2000", model.error());
  auto rt = sgp::Retime::make(*model, grid);
  if (!rt) return fail("workspace", rt.error());
  auto path = sgp::Path::from_case(case_number);
  if (!path) return fail("path", path.error());
  const sgp::RetimeLimits limits = sgp::speed_limit(speed_max, sgp::force_limit(-force_max, force_max));
  sgp::RetimeReport report{};
  auto samples = rt->run(*path, limits, dt, &report);
  if (!samples) return fail("retime", samples.error());
  std::printf("case %u: duration %.17g s (bits %016" PRIx64 "), %zu samples, %u rounds, peak force %.6g N, "
              "peak speed %.6g m/s (the case's own: %.6g s)\n",
              case_number, report.duration, bits(report.duration), samples->size(), report.rounds,
              report.peak_force, report.peak_speed, report.input_duration);
  if (!dump.empty()) {
    std::FILE* f = std::fopen(dump.c_str(), "w");
    if (!f) {
      std::perror(dump.c_str());
      return 1;
    }
    std::fprintf(f, "duration %016" PRIx64 " count %zu\n", bits(report.duration), samples->size());
    for (const sgp::RetimedSample& s : *samples) {
      put_hex(f, &s.t, 1);
      put_hex(f, s.x, 6);
      put_hex(f, s.xd, 6);
      put_hex(f, s.xdd, 6);
      put_hex(f, s.tau, 6);
      put_hex(f, s.d_dot, 6);
      std::fprintf(f, " %" PRIu64 " %u %u\n", s.interval, s.binding, s.binding_limb);
    }
    std::fclose(f);
  }
  // The same workspace into the caller's vector, reused: the same timing.
  std::vector<sgp::RetimedSample> again;
  auto r = rt->run(*path, limits, dt, again);
  if (!r) return fail("retime again", r.error());
  if (again.size() != samples->size() || std::memcmp(again.data(), samples->data(), again.size() * sizeof again[0])) {
    std::fprintf(stderr, "retime: a second run differs\n");
    return 1;
  }
  if (failures(*model, limits) != 0) return 1;
  std::printf("retime: ok\n");
  return 0;
}
