//! What a server does with one request: the [`Handler`] the daemon's one
//! server loop is generic over, and its two implementations.
//!
//! - [`Physics`]: sgpd's own: check the request, solve it by substructures in
//!   the one preallocated workspace, build the response ([`handle`]).
//! - [`Echo`]: the baseline of `sgp bench --raw` (`sgpd --echo`): the
//!   request's seq, tag and t, everything else as [`Response::default`]. The
//!   same loop with this handler costs exactly the IPC, so the daemon's
//!   round trip over the echo's is the solve.
//!
//! Both are allocation-free.

use sgp_core::{substructure, Platform, Workspace};

use crate::wire::{is_well_formed, Request, Response};

/// Turns one request into its response (service time not yet stamped).
pub trait Handler {
    /// The response to `req`. Must not allocate, lock or log.
    fn handle(&mut self, req: &Request) -> Response;
}

/// Answers one request: checks it, solves it by substructures in `ws`, and
/// builds the response (service time not yet stamped). The daemon's whole
/// request handler without the IPC; allocation-free.
pub fn handle(model: &Platform, ws: &mut Workspace, req: &Request) -> Response {
    if !is_well_formed(req) {
        return Response::bad_request(req);
    }
    match substructure::solve(model, ws, &req.sample()) {
        Ok(()) => Response::answer(req, Ok(ws.solution())),
        Err(e) => Response::answer(req, Err(&e)),
    }
}

/// sgpd's handler: the platform and its one workspace.
#[derive(Debug)]
pub struct Physics {
    model: Platform,
    ws: Workspace,
}

impl Physics {
    /// A handler for `model`, with its workspace built.
    pub fn new(model: Platform) -> Self {
        let ws = Workspace::new(&model);
        Self { model, ws }
    }

    /// The model served.
    pub fn model(&self) -> &Platform {
        &self.model
    }
}

impl Handler for Physics {
    #[inline]
    fn handle(&mut self, req: &Request) -> Response {
        handle(&self.model, &mut self.ws, req)
    }
}

/// The echo handler: seq, tag and t of the request, the rest zeros (and
/// NaN where [`Response::default`] has NaN).
#[derive(Debug, Clone, Copy, Default)]
pub struct Echo;

impl Handler for Echo {
    #[inline]
    fn handle(&mut self, req: &Request) -> Response {
        Response { seq: req.seq, tag: req.tag, t: req.t, ..Response::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_core::{Case, Status};

    #[test]
    fn physics_answers_as_the_solver_and_echo_with_zeros() {
        let model = Platform::preset("tsai2000").unwrap();
        let s = Case::new(1).unwrap().samples(201)[50];
        let req = Request::new(7, 9, &s, 0);
        let got = Physics::new(model.clone()).handle(&req);
        let mut ws = Workspace::new(&model);
        substructure::solve(&model, &mut ws, &s).unwrap();
        assert_eq!(got.status(), Some(Status::Ok));
        assert_eq!(got.tau, ws.solution().tau);
        assert_eq!(got.lambda, ws.solution().lambda);
        let echo = Echo.handle(&req);
        assert_eq!((echo.seq, echo.tag, echo.t, echo.status), (7, 9, s.t, 0));
        assert_eq!(echo.tau, [0.0; 6]);
        assert_eq!(echo.lambda, [0.0; 18]);
    }
}
