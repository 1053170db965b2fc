// sgp.hpp: a header-only C++17 wrapper of libsgp's C API (sgp.h).
//
// - RAII handles: sgp::Model, sgp::Workspace, sgp::Client (move-only; the
//   destructor frees).
// - Results as sgp::Expected<T> (a small std::expected-like type), not
//   exceptions: a timeout or a daemon gone is an ordinary outcome of a
//   control cycle, to be handled in the cycle, without unwinding on a
//   real-time thread, and the wrapper works with -fno-exceptions. A
//   failure carries the result code and the library's message
//   (sgp_last_error); success never allocates. value() on a failure
//   throws sgp::BadExpectedAccess (std::abort() without exceptions).
// - Samples: the C structs (sgp::SampleIn, sgp::SampleOut), windows as
//   std::array<SampleIn, N>, vectors as std::array<double, 6> (sgp::Vec6).
// - Motion generation: sgp::Path and sgp::Retime (the time-optimal motion
//   along a path under force and speed limits), the timing as a
//   std::vector<sgp::RetimedSample> (set-up code, not a control cycle).
//
// Threading is the C API's: a Model (and a Path) may be shared by threads;
// a Workspace (and a Retime) is used by one thread at a time; a Client
// belongs to the thread that connected it. See docs/c-api.md.
#ifndef SGP_HPP
#define SGP_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>
#if defined(__cpp_exceptions)
#include <stdexcept>
#endif

#include "sgp.h"

namespace sgp {

/// The most samples one request carries.
inline constexpr std::size_t window = SGP_WINDOW;
/// A 6-vector: a pose [x, y, z (m), phi_x, phi_y, phi_z (rad)], its rates, forces (N), lengths (m).
using Vec6 = std::array<double, 6>;
/// One sample of a request (see sgp.h for its fields by kind).
using SampleIn = sgp_sample_in;
/// The answer to one sample.
using SampleOut = sgp_sample_out;
/// The header of an answer.
using ResponseHeader = sgp_response_header;
/// What a request asks: kind, flags, forward-kinematics guess.
using Request = sgp_request;
/// The options of Client::connect.
using ClientOptions = sgp_client_options;
/// One vehicle sample for motion cueing: t (s), specific force f (m/s^2), angular velocity w (rad/s).
using VehicleSample = sgp_vehicle_sample;
/// The answer to one cue sample (`cued` 0: refused, the state kept; `status` says why).
using CueAnswer = sgp_cue_answer;

/// A failure: the result code and the library's message.
class Error {
 public:
  Error() = default;
  /// The failure of the call that just returned `code` on this thread (reads sgp_last_error).
  static Error last(sgp_result code) {
    Error e;
    e.code_ = code;
    std::size_t n = sgp_last_error(nullptr, 0);
    if (n > 0) {
      e.message_.resize(n + 1);
      sgp_last_error(e.message_.data(), n + 1);
      e.message_.resize(n);
    }
    return e;
  }
  sgp_result code() const { return code_; }
  /// The message (the result code's text when the library said nothing more).
  std::string message() const { return message_.empty() ? std::string(sgp_result_str(code_)) : message_; }

 private:
  sgp_result code_ = SGP_OK;
  std::string message_;
};

#if defined(__cpp_exceptions)
/// Thrown by Expected::value() on a failure.
class BadExpectedAccess : public std::runtime_error {
 public:
  explicit BadExpectedAccess(const Error& e) : std::runtime_error(e.message()), error_(e) {}
  const Error& error() const { return error_; }

 private:
  Error error_;
};
#endif

namespace detail {
[[noreturn]] inline void bad_access(const Error& e) {
#if defined(__cpp_exceptions)
  throw BadExpectedAccess(e);
#else
  (void)e;
  std::abort();
#endif
}
}  // namespace detail

/// A value or the Error of why there is none.
template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : value_(std::move(value)) {}
  Expected(Error error) : error_(std::move(error)) {}
  bool has_value() const { return value_.has_value(); }
  explicit operator bool() const { return has_value(); }
  T& value() & {
    if (!value_) detail::bad_access(error_);
    return *value_;
  }
  T&& value() && {
    if (!value_) detail::bad_access(error_);
    return std::move(*value_);
  }
  T& operator*() { return *value_; }
  T* operator->() { return &*value_; }
  const Error& error() const { return error_; }
  sgp_result code() const { return has_value() ? SGP_OK : error_.code(); }

 private:
  std::optional<T> value_;
  Error error_;
};

/// Success, or the Error of the failure.
template <>
class [[nodiscard]] Expected<void> {
 public:
  Expected() = default;
  Expected(Error error) : error_(std::move(error)) {}
  bool has_value() const { return error_.code() == SGP_OK; }
  explicit operator bool() const { return has_value(); }
  void value() const {
    if (!has_value()) detail::bad_access(error_);
  }
  const Error& error() const { return error_; }
  sgp_result code() const { return error_.code(); }

 private:
  Error error_;
};

namespace detail {
inline Expected<void> check(sgp_result r) {
  if (r == SGP_OK) return {};
  return Error::last(r);
}
}  // namespace detail

/// The name of a sample status ("ok", "limb_too_short", ...).
inline const char* status_str(std::uint32_t status) { return sgp_status_str(status); }

/// A request of `kind` with `flags` (SGP_FLAG_*).
inline Request request(sgp_kind kind, std::uint32_t flags = 0) {
  Request r{};
  r.kind = static_cast<std::uint32_t>(kind);
  r.flags = flags;
  return r;
}

/// A forward-kinematics request whose first sample starts from `guess`.
inline Request fk_from(const Vec6& guess, std::uint32_t flags = 0) {
  Request r = request(SGP_KIND_FK, flags | SGP_FLAG_FK_GUESS);
  for (std::size_t k = 0; k < 6; ++k) r.guess[k] = guess[k];
  return r;
}

/// A sample at time t of three 6-vectors (their meaning by kind: x, x', x''; x, x', tau; d, d', d'').
inline SampleIn sample(double t, const Vec6& a, const Vec6& b, const Vec6& c) {
  SampleIn s{};
  s.t = t;
  for (std::size_t k = 0; k < 6; ++k) {
    s.a[k] = a[k];
    s.b[k] = b[k];
    s.c[k] = c[k];
  }
  return s;
}

/// An answer's `a` (tau for inverse dynamics, x'' forward, x fk), `b`, `c` as Vec6.
inline Vec6 vec6(const double (&v)[6]) { return {v[0], v[1], v[2], v[3], v[4], v[5]}; }

/// A validated platform model. Shareable between threads.
class Model {
 public:
  /// A built-in platform ("tsai2000").
  static Expected<Model> preset(const std::string& name) { return make(sgp_model_preset, name.c_str()); }
  /// A platform TOML file.
  static Expected<Model> from_file(const std::string& path) { return make(sgp_model_from_file, path.c_str()); }
  /// A built-in name or a TOML file path (as `--platform`).
  static Expected<Model> load(const std::string& arg) { return make(sgp_model_load, arg.c_str()); }
  /// Platform TOML text; `origin` names it in messages.
  static Expected<Model> from_toml(const std::string& toml, const std::string& origin = "<string>") {
    sgp_model* m = nullptr;
    sgp_result r = sgp_model_from_toml(toml.c_str(), origin.c_str(), &m);
    if (r != SGP_OK) return Error::last(r);
    return Model(m);
  }

  /// Its name.
  std::string name() const {
    std::size_t n = 0;
    (void)sgp_model_name(get(), nullptr, 0, &n);
    std::string s(n + 1, '\0');
    (void)sgp_model_name(get(), s.data(), s.size(), nullptr);
    s.resize(n);
    return s;
  }
  /// Its content hash.
  std::array<std::uint8_t, SGP_HASH_LEN> hash() const {
    std::array<std::uint8_t, SGP_HASH_LEN> h{};
    (void)sgp_model_hash(get(), h.data());
    return h;
  }
  const sgp_model* get() const { return p_.get(); }

 private:
  struct Free {
    void operator()(sgp_model* m) const { sgp_model_free(m); }
  };
  explicit Model(sgp_model* m) : p_(m) {}
  template <class F>
  static Expected<Model> make(F f, const char* arg) {
    sgp_model* m = nullptr;
    sgp_result r = f(arg, &m);
    if (r != SGP_OK) return Error::last(r);
    return Model(m);
  }
  std::unique_ptr<sgp_model, Free> p_;
};

/// The in-process solver for one platform (the daemon's own handler). One thread at a time.
class Workspace {
 public:
  static Expected<Workspace> make(const Model& model) {
    sgp_workspace* w = nullptr;
    sgp_result r = sgp_workspace_new(model.get(), &w);
    if (r != SGP_OK) return Error::last(r);
    return Workspace(w);
  }

  /// `n` samples at `in` answered into `out` (room for `out_len`). Allocation-free.
  Expected<void> solve(const Request& req, const SampleIn* in, std::size_t n, SampleOut* out, std::size_t out_len,
                       ResponseHeader* header = nullptr) {
    return detail::check(sgp_workspace_solve(p_.get(), &req, in, n, out, out_len, header));
  }
  /// A window of N samples (1 <= N <= SGP_WINDOW).
  template <std::size_t N>
  Expected<void> solve(const Request& req, const std::array<SampleIn, N>& in, std::array<SampleOut, N>& out,
                       ResponseHeader* header = nullptr) {
    static_assert(N >= 1 && N <= SGP_WINDOW, "a request carries 1 to SGP_WINDOW samples");
    return solve(req, in.data(), N, out.data(), N, header);
  }
  /// One sample.
  Expected<SampleOut> solve(const Request& req, const SampleIn& in) {
    SampleOut out;
    sgp_result r = sgp_workspace_solve(p_.get(), &req, &in, 1, &out, 1, nullptr);
    if (r != SGP_OK) return Error::last(r);
    return out;
  }
  /// Motion cueing of one vehicle sample in this workspace's cueing state (at SGP_CUE_RATE Hz);
  /// `reset`: back to the neutral pose at rest first. Allocation-free.
  Expected<CueAnswer> cue(const VehicleSample& v, bool reset = false) {
    SampleIn in;
    (void)sgp_cue_sample(&v, &in);
    auto out = solve(request(SGP_KIND_CUE, reset ? SGP_FLAG_CUE_RESET : 0), in);
    if (!out) return out.error();
    CueAnswer a;
    (void)sgp_cue_answer_of(&*out, &a);
    return a;
  }
  sgp_workspace* get() { return p_.get(); }

 private:
  struct Free {
    void operator()(sgp_workspace* w) const { sgp_workspace_free(w); }
  };
  explicit Workspace(sgp_workspace* w) : p_(w) {}
  std::unique_ptr<sgp_workspace, Free> p_;
};

/// The defaults of Client::connect (hybrid wait, 2 s connect timeout, any platform).
inline ClientOptions default_options() {
  ClientOptions o{};
  (void)sgp_client_options_default(&o);
  return o;
}

/// Options that require the daemon to serve `model`.
inline ClientOptions require(const Model& model, ClientOptions o = default_options()) {
  o.require_platform = true;
  (void)sgp_model_hash(model.get(), o.platform_hash);
  return o;
}

/// A connection to sgpd. Belongs to the thread that connected it; destroy it there.
class Client {
 public:
  /// Connects to the daemon on `service` ("" : the default service).
  static Expected<Client> connect(const std::string& service, const ClientOptions& options = default_options()) {
    sgp_client* c = nullptr;
    sgp_result r = sgp_client_connect(service.empty() ? nullptr : service.c_str(), &options, &c);
    if (r != SGP_OK) return Error::last(r);
    return Client(c);
  }

  /// One request, waiting up to `timeout_ns` for its answers. Allocation-free when it succeeds.
  Expected<void> call(const Request& req, const SampleIn* in, std::size_t n, std::uint64_t timeout_ns, SampleOut* out,
                      std::size_t out_len, ResponseHeader* header = nullptr) {
    return detail::check(sgp_client_call(p_.get(), &req, in, n, timeout_ns, out, out_len, header));
  }
  /// A window of N samples.
  template <std::size_t N>
  Expected<void> call(const Request& req, const std::array<SampleIn, N>& in, std::uint64_t timeout_ns,
                      std::array<SampleOut, N>& out, ResponseHeader* header = nullptr) {
    static_assert(N >= 1 && N <= SGP_WINDOW, "a request carries 1 to SGP_WINDOW samples");
    return call(req, in.data(), N, timeout_ns, out.data(), N, header);
  }
  /// One sample.
  Expected<SampleOut> call(const Request& req, const SampleIn& in, std::uint64_t timeout_ns) {
    SampleOut out;
    sgp_result r = sgp_client_call(p_.get(), &req, &in, 1, timeout_ns, &out, 1, nullptr);
    if (r != SGP_OK) return Error::last(r);
    return out;
  }
  /// Motion cueing of one vehicle sample through this client's cueing state in the daemon;
  /// `reset`: back to the neutral pose at rest first. Allocation-free when it succeeds.
  Expected<CueAnswer> cue(const VehicleSample& v, bool reset, std::uint64_t timeout_ns) {
    CueAnswer a;
    sgp_result r = sgp_client_cue(p_.get(), &v, reset, timeout_ns, &a);
    if (r != SGP_OK) return Error::last(r);
    return a;
  }
  /// Sends without waiting; the value is the request's sequence number.
  Expected<std::uint64_t> submit(const Request& req, const SampleIn* in, std::size_t n) {
    std::uint64_t seq = 0;
    sgp_result r = sgp_client_submit(p_.get(), &req, in, n, &seq);
    if (r != SGP_OK) return Error::last(r);
    return seq;
  }
  /// Waits for request `seq` (up to `timeout_ns` after it was sent).
  Expected<void> wait(std::uint64_t seq, std::uint64_t timeout_ns, SampleOut* out, std::size_t out_len,
                      ResponseHeader* header = nullptr) {
    return detail::check(sgp_client_wait(p_.get(), seq, timeout_ns, out, out_len, header));
  }
  /// The answers of any request answered; SGP_NOT_READY when none is.
  Expected<void> poll(SampleOut* out, std::size_t out_len, ResponseHeader& header) {
    return detail::check(sgp_client_poll(p_.get(), out, out_len, &header));
  }
  /// Connects again (to a restarted daemon).
  Expected<void> reconnect() { return detail::check(sgp_client_reconnect(p_.get())); }
  /// Answers from another daemon than the answer before them (one restarted
  /// between two requests; its fk answers started cold).
  Expected<std::uint64_t> server_changes() {
    std::uint64_t n = 0;
    sgp_result r = sgp_client_server_changes(p_.get(), &n);
    if (r != SGP_OK) return Error::last(r);
    return n;
  }
  sgp_client* get() { return p_.get(); }

 private:
  struct Free {
    void operator()(sgp_client* c) const { (void)sgp_client_free(c); }
  };
  explicit Client(sgp_client* c) : p_(c) {}
  std::unique_ptr<sgp_client, Free> p_;
};

/// One instant of a motion: t, x, x', x'' (a trajectory's row).
using MotionSample = sgp_motion_sample;
/// A pose to pass at a time t.
using Waypoint = sgp_waypoint;
/// One sample of a timing: the motion, its forces and limb rates, what binds it.
using RetimedSample = sgp_retimed_sample;
/// The force range and speed limit of a timing (each with its flag).
using RetimeLimits = sgp_retime_limits;
/// What Retime::run found (or, after a failure, where it failed: `failure`).
using RetimeReport = sgp_retime_report;
/// What Retime::check found of a given timing.
using TimingCheck = sgp_timing_check;

/// `limits` with the force range [min, max] (N).
inline RetimeLimits force_limit(double min, double max, RetimeLimits limits = {}) {
  limits.use_force = true;
  limits.force_min = min;
  limits.force_max = max;
  return limits;
}
/// `limits` with the speed limit abs(d_i') <= `max` (m/s).
inline RetimeLimits speed_limit(double max, RetimeLimits limits = {}) {
  limits.use_speed = true;
  limits.speed_max = max;
  return limits;
}
/// The model's own `[limits]` (neither flag set without one).
inline RetimeLimits limits_of(const Model& model) {
  RetimeLimits l{};
  (void)sgp_retime_limits_of(model.get(), &l);
  return l;
}

namespace detail {
/// The rows of `v`; never NULL (the C API refuses NULL whatever the count: an empty vector is then
/// the call's own error, too few rows).
template <class T>
const T* rows(const std::vector<T>& v) {
  static const T none{};
  return v.empty() ? &none : v.data();
}
}  // namespace detail

/// A geometric path x(s): a reference case, a trajectory's samples or waypoints. Shareable between threads.
class Path {
 public:
  /// Reference case `number` (1 to 7) over one period.
  static Expected<Path> from_case(std::uint32_t number) {
    sgp_path* p = nullptr;
    sgp_result r = sgp_path_from_case(number, &p);
    if (r != SGP_OK) return Error::last(r);
    return Path(p);
  }
  /// A trajectory's samples (t strictly increasing; quintic Hermite between them).
  /// On SGP_PATH_INVALID, `*row` (when given) is the 1-based row the message names.
  static Expected<Path> from_samples(const std::vector<MotionSample>& samples, std::size_t* row = nullptr) {
    sgp_path* p = nullptr;
    sgp_result r = sgp_path_from_samples(detail::rows(samples), samples.size(), &p, row);
    if (r != SGP_OK) return Error::last(r);
    return Path(p);
  }
  /// The clamped cubic spline through waypoints (zero rates at both ends).
  static Expected<Path> from_waypoints(const std::vector<Waypoint>& points, std::size_t* row = nullptr) {
    sgp_path* p = nullptr;
    sgp_result r = sgp_path_from_waypoints(detail::rows(points), points.size(), &p, row);
    if (r != SGP_OK) return Error::last(r);
    return Path(p);
  }
  /// The path parameter's range [start, end] (s).
  std::pair<double, double> range() const {
    std::pair<double, double> r{0.0, 0.0};
    (void)sgp_path_range(get(), &r.first, &r.second);
    return r;
  }
  const sgp_path* get() const { return p_.get(); }

 private:
  struct Free {
    void operator()(sgp_path* p) const { sgp_path_free(p); }
  };
  explicit Path(sgp_path* p) : p_(p) {}
  std::unique_ptr<sgp_path, Free> p_;
};

/// The time-optimal motion along a path under force and speed limits, on a grid of a fixed size
/// (docs/retime.md). One thread at a time.
class Retime {
 public:
  /// A workspace for grids of `grid` points (at least 2) on `model`.
  static Expected<Retime> make(const Model& model, std::size_t grid = SGP_RETIME_GRID) {
    sgp_retime* p = nullptr;
    sgp_result r = sgp_retime_new(model.get(), grid, &p);
    if (r != SGP_OK) return Error::last(r);
    return Retime(p);
  }

  /// The timing of `path` under `limits`, sampled every `dt` s, into `out` (resized to the samples; it
  /// grows only when they do not fit its capacity). `report` (when given) gets the figures, or where it
  /// failed.
  Expected<void> run(const Path& path, const RetimeLimits& limits, double dt, std::vector<RetimedSample>& out,
                     RetimeReport* report = nullptr) {
    out.resize(out.capacity());
    std::size_t count = 0;
    sgp_result r = sgp_retime_run(p_.get(), path.get(), &limits, dt, out.data(), out.size(), &count, report);
    if (r == SGP_BUFFER_TOO_SMALL) {
      // The timing is kept in the workspace: copied out, not computed again.
      out.resize(count);
      r = sgp_retime_samples(p_.get(), out.data(), out.size(), &count);
    }
    if (r != SGP_OK) {
      out.clear();
      return Error::last(r);
    }
    out.resize(count);
    return {};
  }
  /// The timing as a new vector (value() throws sgp::BadExpectedAccess on a failure).
  Expected<std::vector<RetimedSample>> run(const Path& path, const RetimeLimits& limits, double dt = SGP_RETIME_DT,
                                           RetimeReport* report = nullptr) {
    std::vector<RetimedSample> out;
    Expected<void> r = run(path, limits, dt, out, report);
    if (!r) return r.error();
    return out;
  }

  /// How far the timing of `samples` is from `limits`: the largest uniform time scale, the share executable.
  Expected<TimingCheck> check(const std::vector<MotionSample>& samples, const RetimeLimits& limits) {
    TimingCheck c{};
    sgp_result r = sgp_retime_check(p_.get(), detail::rows(samples), samples.size(), &limits, &c);
    if (r != SGP_OK) return Error::last(r);
    return c;
  }
  sgp_retime* get() { return p_.get(); }

 private:
  struct Free {
    void operator()(sgp_retime* p) const { sgp_retime_free(p); }
  };
  explicit Retime(sgp_retime* p) : p_(p) {}
  std::unique_ptr<sgp_retime, Free> p_;
};

}  // namespace sgp

#endif  // SGP_HPP
