//! The initial step estimate CVODE and ARKODE share (SUNDIALS 6.4.1 `cvHin`,
//! `cvUpperBoundH0` in cvode.c; `arkHin`, `arkUpperBoundH0` in arkode.c — the same
//! algorithm with the same constants): a step whose second-derivative estimate meets the
//! tolerance, bounded below by round-off and above by a tenth of the interval and the
//! initial slope.

/// HLB_FACTOR / H0_LBFACTOR, HUB_FACTOR / H0_UBFACTOR, H_BIAS / H0_BIAS, MAX_ITERS / H0_ITERS.
const LB_FACTOR: f64 = 100.0;
const UB_FACTOR: f64 = 0.1;
const BIAS: f64 = 0.5;
const ITERS: usize = 4;

/// `max_i |f0_i| / (0.1 |y0_i| + 1/ewt_i)`: the inverse of the slope's step bound.
pub fn upper_bound_inverse(y0: &[f64], f0: &[f64], ewt: &[f64]) -> f64 {
    let mut hub_inv: f64 = 0.0;
    for i in 0..y0.len() {
        let denom = UB_FACTOR * y0[i].abs() + 1.0 / ewt[i];
        hub_inv = hub_inv.max(f0[i].abs() / denom);
    }
    hub_inv
}

/// The signed initial step from `t0` toward `tout`. `ydd_norm(h)` is the WRMS norm of
/// `(f(t0 + h, y0 + h f0) − f0)/h` (one right-hand side evaluation); its error is returned
/// when it fails in the first two rounds (later rounds fall back to the last good step).
pub fn estimate<E>(
    t0: f64,
    tout: f64,
    hub_inv: f64,
    mut ydd_norm: impl FnMut(f64) -> Result<f64, E>,
) -> Result<f64, E> {
    let tdiff = tout - t0;
    let sign = if tdiff > 0.0 { 1.0 } else { -1.0 };
    let tdist = tdiff.abs();
    let tround = f64::EPSILON * t0.abs().max(tout.abs());
    let hlb = LB_FACTOR * tround;
    let mut hub = UB_FACTOR * tdist;
    if hub * hub_inv > 1.0 {
        hub = 1.0 / hub_inv;
    }
    let mut hg = (hlb * hub).sqrt();
    if hub < hlb {
        return Ok(sign * hg);
    }
    let mut hs = hg;
    let mut hnew = hg;
    for count1 in 1..=ITERS {
        let mut ydd = None;
        let mut last_err = None;
        for _ in 0..ITERS {
            match ydd_norm(hg * sign) {
                Ok(v) => {
                    ydd = Some(v);
                    break;
                }
                Err(e) => {
                    last_err = Some(e);
                    hg *= 0.2;
                }
            }
        }
        let Some(yddnrm) = ydd else {
            if count1 <= 2 {
                return Err(last_err.expect("an error was recorded"));
            }
            hnew = hs;
            break;
        };
        hs = hg;
        hnew = if yddnrm * hub * hub > 2.0 { (2.0 / yddnrm).sqrt() } else { (hg * hub).sqrt() };
        if count1 == ITERS {
            break;
        }
        let hrat = hnew / hg;
        if hrat > 0.5 && hrat < 2.0 {
            break;
        }
        if count1 > 1 && hrat > 2.0 {
            hnew = hg;
            break;
        }
        hg = hnew;
    }
    Ok(sign * (BIAS * hnew).clamp(hlb, hub))
}
