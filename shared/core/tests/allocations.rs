//! Solving allocates nothing: a counting global allocator over thousands of
//! solves, both routes, good and bad samples, after the workspaces are built.

mod common;

use common::{allocations, assert_allocations_are_counted, home, platform, trajectory};
use sgp_core::alloc_count::CountingAllocator;
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::{substructure, Sample, Workspace};

/// sgp's counting allocator: `common::allocations()` counts this thread's.
#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn solving_allocates_nothing() {
    for (case, plat) in [("case2", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        let mut samples = trajectory(case);
        // Bad samples too: their error path must not allocate either.
        let mut nan = Sample::at_rest(0.0, home(plat));
        nan.x[1] = f64::NAN;
        let mut singular = Sample::at_rest(0.0, home(plat));
        singular.x[4] = std::f64::consts::FRAC_PI_2;
        samples.extend([nan, singular]);
        let mut ws = Workspace::new(&model);
        let mut dws = DenseWorkspace::new(&model);
        let before = allocations();
        let mut solved = 0u32;
        for _ in 0..10 {
            for s in &samples {
                solved += substructure::solve(&model, &mut ws, s).is_ok() as u32;
                solved += dense::solve(&model, &mut dws, s).is_ok() as u32;
            }
        }
        let after = allocations();
        assert!(solved as usize >= 10 * 2 * (samples.len() - 2));
        assert_eq!(after - before, 0, "{case}: {} allocations in {} solves", after - before, 20 * samples.len());
    }
    assert_allocations_are_counted();
}

#[test]
fn checking_limits_allocates_nothing() {
    for (case, plat) in [("case6", "tsai2000_limits"), ("p2", "desk6_limits")] {
        let model = platform(plat);
        let samples = trajectory(case);
        let mut ws = Workspace::new(&model);
        let before = allocations();
        let mut broken = 0u32;
        for s in &samples {
            if substructure::solve(&model, &mut ws, s).is_ok() {
                let check = sgp_core::limits::check(&model, &s.x, ws.solution());
                broken += !check.is_clear() as u32;
                std::hint::black_box(sgp_core::limits::measure(&model, model.limits(), &s.x));
            }
        }
        assert_eq!(allocations() - before, 0, "{case}: limits::check allocated");
        if case == "case6" {
            assert!(broken > 0, "the checks run past their early returns");
        }
    }
}

#[test]
fn retiming_allocates_nothing_per_grid_point() {
    use sgp_core::path::Path;
    use sgp_core::retime::{coefficients, parameterize, RetimeLimits, RetimeWorkspace};
    let model = platform("tsai2000");
    let path = Path::from_case(sgp_core::Case::new(1).unwrap());
    let limits = RetimeLimits { force: Some([-40.0, 40.0]), speed: Some(1.0) };
    let mut rws = RetimeWorkspace::new(&model, 1000).unwrap();
    coefficients(&model, &mut rws, &path).unwrap();
    parameterize(&mut rws, &limits).unwrap();
    let before = allocations();
    for _ in 0..3 {
        coefficients(&model, &mut rws, &path).unwrap();
        parameterize(&mut rws, &limits).unwrap();
    }
    assert_eq!(allocations() - before, 0, "coefficients + parameterize allocated");
    assert!(rws.duration() > 0.0);
}
