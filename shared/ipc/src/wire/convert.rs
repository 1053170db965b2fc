//! Conversion between the wire's arrays and the solver's types, here and
//! only here: the request samples of each kind ([`SampleIn`]'s
//! constructors and readers) and the answers ([`SampleOut`] of a solution,
//! a failure, a cue; and read back).

use std::mem::MaybeUninit;

use super::*;

impl SampleIn {
    /// An inverse-dynamics sample.
    pub fn inverse(s: &Sample) -> Self {
        Self { t: s.t, a: s.x, b: s.xd, c: s.xdd }
    }

    /// A forward-dynamics sample: the state (x, x' of `state`; its x'' is
    /// not sent) and the actuator forces (N).
    pub fn forward(state: &Sample, tau: &[f64; 6]) -> Self {
        Self { t: state.t, a: state.x, b: state.xd, c: *tau }
    }

    /// A forward-kinematics sample at time `t` (s).
    pub fn fk(t: f64, input: &LimbInput) -> Self {
        Self { t, a: input.d, b: input.d_dot, c: input.d_ddot }
    }

    /// The inverse-dynamics sample it carries.
    pub fn sample(&self) -> Sample {
        Sample { t: self.t, x: self.a, xd: self.b, xdd: self.c }
    }

    /// The forward-dynamics state (x'' zero) and forces it carries.
    pub fn state_and_tau(&self) -> (Sample, [f64; 6]) {
        (Sample { t: self.t, x: self.a, xd: self.b, xdd: [0.0; 6] }, self.c)
    }

    /// The limb lengths and rates it carries.
    pub fn limb_input(&self) -> LimbInput {
        LimbInput { d: self.a, d_dot: self.b, d_ddot: self.c }
    }

    /// A motion-cueing sample: t, then `a` = [fx, fy, fz, wx, wy, wz]
    /// (m/s^2, rad/s, vehicle frame); `b`, `c` zeros (ignored).
    pub fn cue(v: &VehicleSample) -> Self {
        Self { t: v.t, a: [v.f[0], v.f[1], v.f[2], v.w[0], v.w[1], v.w[2]], ..Self::default() }
    }

    /// The vehicle sample it carries (`a` = [fx, fy, fz, wx, wy, wz]).
    pub fn vehicle(&self) -> VehicleSample {
        VehicleSample { t: self.t, f: [self.a[0], self.a[1], self.a[2]], w: [self.a[3], self.a[4], self.a[5]] }
    }
}

/// The detail fields of an inverse-solve failure.
fn solve_detail(e: &SolveError) -> (u32, f64) {
    match *e {
        SolveError::NonFiniteInput { field } => (
            match field {
                InputField::T => column::T,
                InputField::X(k) => column::A + k as u32,
                InputField::Xd(k) => column::B + k as u32,
                InputField::Xdd(k) => column::C + k as u32,
            },
            f64::NAN,
        ),
        SolveError::LimbTooShort { limb, length } | SolveError::OutOfStroke { limb, length, .. } => {
            (limb as u32, length)
        }
        SolveError::LimbVertical { limb, tilt } => (limb as u32, tilt),
        SolveError::SingularPose { condition } => (0, condition),
        SolveError::PitchSingular { pitch } => (0, pitch),
        SolveError::NonFiniteResult => (0, f64::NAN),
    }
}

impl SampleOut {
    fn failed(t: f64, status: Status, (detail_index, detail_value): (u32, f64), condition: f64) -> Self {
        Self { status: status.code(), detail_index, detail_value, condition, t, ..Self::default() }
    }

    /// The answer to an inverse-dynamics sample at time `t` (s).
    pub fn inverse(t: f64, outcome: Result<&Solution, &SolveError>, skip_lambda: bool) -> Self {
        let mut out = MaybeUninit::uninit();
        Self::write_inverse(&mut out, t, outcome, skip_lambda);
        // SAFETY: `write_inverse` initializes `out`.
        unsafe { out.assume_init() }
    }

    /// [`SampleOut::inverse`] written into `out` in place, every field once
    /// (the daemon's response slot in shared memory: nothing is built on
    /// the stack and copied), and returned initialized.
    #[inline]
    pub fn write_inverse<'a>(
        out: &'a mut MaybeUninit<Self>,
        t: f64,
        outcome: Result<&Solution, &SolveError>,
        skip_lambda: bool,
    ) -> &'a mut Self {
        let sol = match outcome {
            Ok(sol) => sol,
            Err(e) => return out.write(Self::failed(t, e.status(), solve_detail(e), e.condition())),
        };
        // Every field of `SampleOut` is named here: a field added to it
        // stops the build until it is written below too.
        let _every_field = |o: Self| {
            let Self {
                status: _,
                detail_index: _,
                t: _,
                a: _,
                b: _,
                c: _,
                lambda: _,
                condition: _,
                detail_value: _,
                extra: _,
                iterations: _,
                warnings: _,
            } = o;
        };
        let p = out.as_mut_ptr();
        // SAFETY: `p` is `out`'s, valid and aligned for writes; each field is
        // written once through a raw pointer (no reference to the
        // uninitialized whole), and with every field written (the list
        // above; `SampleOut` is `repr(C)` without padding, 336 bytes, pinned
        // by the layout test) `out` is initialized. `lambda`, a `[f64; 18]`,
        // is two `[f64; 9]` one after the other (an array's layout).
        unsafe {
            (&raw mut (*p).status).write(0);
            (&raw mut (*p).detail_index).write(0);
            (&raw mut (*p).t).write(t);
            (&raw mut (*p).a).write(sol.tau);
            (&raw mut (*p).b).write(sol.d);
            (&raw mut (*p).c).write(sol.d_dot);
            // In halves: the compiler copies 72 bytes in registers where it
            // calls `memcpy` for 144 (and for a choice of two arrays, twice).
            let lambda = (&raw mut (*p).lambda).cast::<[f64; 9]>();
            if skip_lambda {
                lambda.write([0.0; 9]);
                lambda.add(1).write([0.0; 9]);
            } else {
                let half = sol.lambda.as_ptr().cast::<[f64; 9]>();
                lambda.write(half.read());
                lambda.add(1).write(half.add(1).read());
            }
            (&raw mut (*p).condition).write(sol.condition);
            (&raw mut (*p).detail_value).write(f64::NAN);
            (&raw mut (*p).extra).write(f64::NAN);
            (&raw mut (*p).iterations).write(0);
            (&raw mut (*p).warnings).write(0);
            out.assume_init_mut()
        }
    }

    /// The answer to a forward-dynamics sample at time `t` (s).
    pub fn forward(t: f64, outcome: Result<&FdSolution, &FdError>, skip_lambda: bool) -> Self {
        match outcome {
            Ok(sol) => Self {
                t,
                a: sol.xdd,
                lambda: if skip_lambda { [0.0; 18] } else { sol.lambda },
                condition: sol.condition,
                extra: sol.mass_condition,
                ..Self::default()
            },
            Err(e) => {
                let detail = match *e {
                    FdError::NonFiniteTau { limb } => (column::C + limb as u32, f64::NAN),
                    FdError::State(ref s) => solve_detail(s),
                    FdError::SingularMass { condition } => (0, condition),
                    FdError::NonFiniteResult => (0, f64::NAN),
                };
                let condition = match e {
                    FdError::State(s) => s.condition(),
                    _ => f64::NAN,
                };
                Self::failed(t, e.status(), detail, condition)
            }
        }
    }

    /// The answer to a forward-kinematics sample at time `t` (s). For
    /// `assembly_mode`, `a` holds the pose found.
    pub fn fk(t: f64, outcome: Result<&FkSolution, &FkError>) -> Self {
        match outcome {
            Ok(sol) => Self {
                t,
                a: sol.x,
                b: sol.xd,
                c: sol.xdd,
                condition: sol.condition,
                extra: sol.residual,
                iterations: sol.iterations,
                ..Self::default()
            },
            Err(e) => {
                let (detail, condition) = match *e {
                    FkError::NonFiniteInput { field } => (
                        (
                            match field {
                                FkField::D(k) => column::A + k as u32,
                                FkField::DDot(k) => column::B + k as u32,
                                FkField::DDdot(k) => column::C + k as u32,
                                FkField::Guess(k) => column::GUESS + k as u32,
                            },
                            f64::NAN,
                        ),
                        f64::NAN,
                    ),
                    FkError::NotConverged { iterations, residual } => ((iterations, residual), f64::NAN),
                    FkError::SingularJacobian { condition, iterations } => ((iterations, condition), condition),
                    FkError::Pose(ref s) => (solve_detail(s), s.condition()),
                    FkError::AssemblyMode { .. } | FkError::NonFiniteResult => ((0, f64::NAN), f64::NAN),
                };
                let mut out = Self::failed(t, e.status(), detail, condition);
                if let FkError::AssemblyMode { x } = e {
                    out.a = *x;
                }
                out
            }
        }
    }

    /// This answer with the design limits `check` marked: the
    /// [`LimitKind`] bits in `warnings`, the first breach's limb in
    /// `detail_index` and its value in `detail_value`. A clear check
    /// changes nothing. Allocation-free.
    pub fn with_limits(mut self, check: &LimitCheck) -> Self {
        self.mark_limits(check);
        self
    }

    /// [`SampleOut::with_limits`] in place (the daemon's response slot).
    pub fn mark_limits(&mut self, check: &LimitCheck) {
        if let Some(first) = check.first {
            self.warnings = check.flags;
            self.detail_index = first.limb as u32;
            self.detail_value = first.value;
        }
    }

    /// The design limits this answer reports broken (see
    /// [`SampleOut::with_limits`]): clear without warnings.
    pub fn limit_check(&self) -> LimitCheck {
        let first = LimitKind::in_flags(self.warnings).next().map(|kind| Breach {
            kind,
            limb: self.detail_index as u8,
            value: self.detail_value,
        });
        LimitCheck { flags: self.warnings, first }
    }

    /// The answer to a cued sample: `cued` the cueing step's result, `solved`
    /// the inverse solve of its platform sample, `check` the design limits
    /// it breaks (when solved on a platform with `[limits]`). The sample
    /// and what it delivers are given even when the solve failed.
    pub fn cue(cued: &CueSample, solved: Result<&Solution, &SolveError>, check: Option<&LimitCheck>) -> Self {
        let s = &cued.sample;
        let mut out = match solved {
            Ok(sol) => {
                let mut o = Self { condition: sol.condition, ..Self::default() };
                o.lambda[cue_slot::TAU..cue_slot::TAU + 6].copy_from_slice(&sol.tau);
                o.lambda[cue_slot::D..cue_slot::D + 6].copy_from_slice(&sol.d);
                match check {
                    Some(c) => o.with_limits(c),
                    None => o,
                }
            }
            Err(e) => Self::failed(s.t, e.status(), solve_detail(e), e.condition()),
        };
        out.t = s.t;
        out.a = s.x;
        out.b = s.xd;
        out.c = s.xdd;
        out.lambda[cue_slot::F_D..cue_slot::F_D + 3].copy_from_slice(&cued.delivered.f);
        out.lambda[cue_slot::OMEGA_D..cue_slot::OMEGA_D + 3].copy_from_slice(&cued.delivered.omega);
        out.extra = cued.kappa;
        out.iterations = cued.flags.0;
        out
    }

    /// The answer to a cue sample that was not cued (the client's state
    /// kept): `kappa` (`extra`) NaN, everything else as a failure.
    pub fn not_cued(t: f64, e: &CueError) -> Self {
        let (status, detail) = match e {
            CueError::NonFinite { column } => (
                Status::NonFiniteInput,
                (VEHICLE_COLUMNS.iter().position(|c| c == column).unwrap_or(0) as u32, f64::NAN),
            ),
            CueError::NoNeutral => (Status::NoNeutral, (0, f64::NAN)),
            CueError::NeutralInadmissible { margin, .. } => (Status::NeutralInadmissible, (0, *margin)),
            CueError::BadStep { dt } => (Status::BadTimeStep, (0, *dt)),
            // Offline only (`--fit-gain`), never from a step.
            CueError::NoFeasibleGain { gain, .. } => (Status::BadRequest, (0, *gain)),
        };
        Self::failed(t, status, detail, f64::NAN)
    }

    /// The cue answer it carries, or None when the sample was not cued
    /// (`extra`, kappa, is NaN: the status says why; the state was kept).
    pub fn cue_answer(&self) -> Option<CueAnswer> {
        if self.extra.is_nan() {
            return None;
        }
        let l = &self.lambda;
        let pick = |k: usize| -> [f64; 6] { std::array::from_fn(|j| l[k + j]) };
        let three = |k: usize| -> [f64; 3] { std::array::from_fn(|j| l[k + j]) };
        Some(CueAnswer {
            sample: Sample { t: self.t, x: self.a, xd: self.b, xdd: self.c },
            delivered: Delivered { f: three(cue_slot::F_D), omega: three(cue_slot::OMEGA_D) },
            flags: CueFlags(self.iterations),
            kappa: self.extra,
            status: Status::from_code(self.status).unwrap_or(Status::NonFiniteResult),
            tau: pick(cue_slot::TAU),
            d: pick(cue_slot::D),
            condition: self.condition,
            limits: self.limit_check(),
        })
    }

    /// The answer to a sample of a request this version cannot read.
    pub fn bad_request(t: f64, unknown_flags: u32) -> Self {
        Self { t, status: Status::BadRequest.code(), detail_index: unknown_flags, ..Self::default() }
    }

    /// The status, if the code is one this build knows.
    pub fn status(&self) -> Option<Status> {
        Status::from_code(self.status)
    }

    /// The inverse-dynamics solution it carries (meaningful when ok).
    pub fn solution(&self) -> Solution {
        Solution { tau: self.a, lambda: self.lambda, d: self.b, d_dot: self.c, condition: self.condition }
    }

    /// The forward-dynamics solution it carries (meaningful when ok).
    pub fn fd_solution(&self) -> FdSolution {
        FdSolution { xdd: self.a, lambda: self.lambda, condition: self.condition, mass_condition: self.extra }
    }

    /// The forward-kinematics solution it carries (meaningful when ok).
    pub fn fk_solution(&self) -> FkSolution {
        FkSolution {
            x: self.a,
            xd: self.b,
            xdd: self.c,
            iterations: self.iterations,
            residual: self.extra,
            condition: self.condition,
        }
    }
}
