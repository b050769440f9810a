//! `<SundialsExtra>`: the CVODE/ARKODE Set-function names FhSim passes through, with the
//! values each accepts (ranges from the CVODE and ARKODE user guides, SUNDIALS 7.x).

use super::diag::{did_you_mean, Ctx};
use super::types::{ExtraValue, Method, SundialsExtraEntry};
use super::xml::XElement;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Family {
    Cvode,
    Arkode,
    /// Both packages (the fixed-point solver is a shared SUNNonlinearSolver).
    Both,
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    /// An integer in `min..=max`.
    Int(i64, i64),
    /// A real > 0.
    PositiveReal,
    /// `ARKodeSetOrder`: an integer; the simulation layer checks it against the orders of
    /// the method's built-in tables.
    Order,
    /// `ARKodeSetTableNum`: Butcher table name(s), resolved by the simulation layer.
    Table,
    /// One of these keywords (case-insensitive); stored as listed.
    Keyword(&'static [&'static str]),
}

const POS: Kind = Kind::Int(1, i64::MAX);

const KEYS: &[(&str, Family, Kind)] = &[
    // CVODE (cvode.h): CVodeSetMaxOrd accepts 1..=5 for BDF.
    ("CVodeSetMaxOrd", Family::Cvode, Kind::Int(1, 5)),
    ("CVodeSetMaxNumSteps", Family::Cvode, POS),
    ("CVodeSetInitStep", Family::Cvode, Kind::PositiveReal),
    ("CVodeSetMinStep", Family::Cvode, Kind::PositiveReal),
    ("CVodeSetMaxStep", Family::Cvode, Kind::PositiveReal),
    ("CVodeSetMaxNonlinIters", Family::Cvode, POS),
    ("CVodeSetNonlinConvCoef", Family::Cvode, Kind::PositiveReal),
    ("CVodeSetMaxErrTestFails", Family::Cvode, POS),
    ("CVodeSetMaxConvFails", Family::Cvode, POS),
    ("CVodeSetMaxStepsBetweenJac", Family::Cvode, POS),
    ("CVodeSetLSetupFrequency", Family::Cvode, POS),
    ("CVodeSetDeltaGammaMaxLSetup", Family::Cvode, Kind::PositiveReal),
    ("CVodeSetEpsLin", Family::Cvode, Kind::PositiveReal),
    // CVodeSetStabLimDet: a booleantype, 0 or 1.
    ("CVodeSetStabLimDet", Family::Cvode, Kind::Int(0, 1)),
    // SUNNonlinSol_FixedPoint(y, m): the Anderson acceleration depth m >= 0.
    ("SUNNonlinSol_FixedPoint", Family::Both, Kind::Int(0, i64::MAX)),
    // ARKODE (arkode.h).
    ("ARKodeSetTableNum", Family::Arkode, Kind::Table),
    ("ARKodeSetOrder", Family::Arkode, Kind::Order),
    ("ARKodeSetFixedStep", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetInitStep", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMinStep", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMaxStep", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMaxNumSteps", Family::Arkode, POS),
    ("ARKodeSetMaxErrTestFails", Family::Arkode, POS),
    ("ARKodeSetMaxNonlinIters", Family::Arkode, POS),
    ("ARKodeSetMaxConvFails", Family::Arkode, POS),
    ("ARKodeSetLSetupFrequency", Family::Arkode, POS),
    ("ARKodeSetJacEvalFrequency", Family::Arkode, POS),
    // ARKodeSetPredictorMethod: 0 trivial, 1 maximum order, 2 variable order, 3 cutoff
    // order, 4 bootstrap and 5 minimum correction (4 and 5 deprecated in SUNDIALS 6, still
    // accepted by 6.4.1).
    ("ARKodeSetPredictorMethod", Family::Arkode, Kind::Int(0, 5)),
    // SUNAdaptController by name (SUNDIALS 7), or the 6.x ARKStepSetAdaptivityMethod number.
    ("ARKodeSetAdaptController", Family::Arkode, Kind::Keyword(&["PID", "PI", "I", "ExpGus", "ImpGus", "ImExGus"])),
    ("ARKodeSetAdaptivityMethod", Family::Arkode, Kind::Int(0, 5)),
    ("ARKodeSetSmallNumEFails", Family::Arkode, POS),
    ("ARKodeSetInterpolantType", Family::Arkode, Kind::Keyword(&["Hermite", "Lagrange"])),
    ("ARKodeSetInterpolantDegree", Family::Arkode, Kind::Int(0, 5)),
    ("ARKodeSetDeduceImplicitRhs", Family::Arkode, Kind::Int(0, 1)),
    ("ARKodeSetNonlinConvCoef", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetNonlinCRDown", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetNonlinRDiv", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetDeltaGammaMax", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetEpsLin", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetSafetyFactor", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetErrorBias", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMaxGrowth", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMinReduction", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMaxFirstGrowth", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMaxEFailGrowth", Family::Arkode, Kind::PositiveReal),
    ("ARKodeSetMaxCFailGrowth", Family::Arkode, Kind::PositiveReal),
];

/// The same setting in the other package (`CVodeSetMaxNumSteps` ↔ `ARKodeSetMaxNumSteps`,
/// and the two whose names differ).
fn counterpart(key: &str) -> Option<&'static str> {
    let other = match key {
        "CVodeSetDeltaGammaMaxLSetup" => "ARKodeSetDeltaGammaMax",
        "ARKodeSetDeltaGammaMax" => "CVodeSetDeltaGammaMaxLSetup",
        "CVodeSetMaxStepsBetweenJac" => "ARKodeSetJacEvalFrequency",
        "ARKodeSetJacEvalFrequency" => "CVodeSetMaxStepsBetweenJac",
        k => {
            let (from, to) =
                if k.starts_with("CVodeSet") { ("CVodeSet", "ARKodeSet") } else { ("ARKodeSet", "CVodeSet") };
            let name = format!("{to}{}", k.strip_prefix(from)?);
            return KEYS.iter().map(|(k, _, _)| *k).find(|k| *k == name);
        }
    };
    Some(other)
}

fn family_of(method: Method) -> Option<Family> {
    match method {
        Method::Bdf => Some(Family::Cvode),
        Method::Dirk | Method::Ark | Method::Erk => Some(Family::Arkode),
        Method::BackwardEulerI => None,
    }
}

fn family_name(f: Family) -> &'static str {
    match f {
        Family::Cvode => "CVODE",
        Family::Arkode => "ARKODE",
        Family::Both => "SUNDIALS",
    }
}

/// The keys valid for a method (all SUNDIALS keys when the method is unknown).
fn valid_keys(family: Option<Family>) -> Vec<&'static str> {
    KEYS.iter()
        .filter(|(_, f, _)| family.is_none_or(|fam| *f == fam || *f == Family::Both))
        .map(|(k, _, _)| *k)
        .collect()
}

/// Parses the entries of `<SundialsExtra>`. `method` is `None` when `Method` was invalid;
/// keys are then checked against every SUNDIALS key. The Engine case is rejected by the
/// caller before this is reached.
pub(crate) fn sundials_extra(cx: &mut Ctx<'_>, el: &XElement, method: Option<Method>) -> Vec<SundialsExtraEntry> {
    cx.check_children(el, &[]);
    let family = method.and_then(family_of);
    let valid = valid_keys(family);
    let mut entries = Vec::new();
    for a in &el.attrs {
        let key = a.attr.name.as_str();
        let Some(&(_, key_family, kind)) = KEYS.iter().find(|(k, _, _)| *k == key) else {
            let message = format!(
                "unknown <SundialsExtra> key '{key}'{}; valid keys: {}{}",
                method.map_or(String::new(), |m| format!(" for Method=\"{}\"", m.keyword())),
                valid.join(", "),
                did_you_mean(key, &valid)
            );
            cx.err(a.attr.span, message);
            continue;
        };
        if let (Some(m), Some(fam)) = (method, family) {
            if key_family != fam && key_family != Family::Both {
                let counterpart = counterpart(key).filter(|k| valid.contains(k));
                let message = format!(
                    "<SundialsExtra> key '{key}' is {} setting, but Method=\"{}\" runs on {}; {}valid keys: {}",
                    match key_family {
                        Family::Arkode => "an ARKODE",
                        _ => "a CVODE",
                    },
                    m.keyword(),
                    family_name(fam),
                    counterpart.map_or(String::new(), |k| format!("use '{k}' instead; ")),
                    valid.join(", ")
                );
                cx.err(a.attr.span, message);
                continue;
            }
        }
        let value = match kind {
            Kind::Int(min, max) => cx.int_in("SundialsExtra", a, min, max).map(ExtraValue::Int),
            Kind::PositiveReal => cx.positive_real("SundialsExtra", a).map(ExtraValue::Real),
            Kind::Order => cx.int_in("SundialsExtra", a, i64::MIN, i64::MAX).map(ExtraValue::Int),
            Kind::Table => Some(ExtraValue::Tables(a.attr.value.clone())),
            Kind::Keyword(words) => {
                let v = a.attr.value.trim();
                match words.iter().find(|w| w.eq_ignore_ascii_case(v)) {
                    Some(w) => Some(ExtraValue::Keyword((*w).to_string())),
                    None => {
                        let why = format!("valid values: {}{}", words.join(", "), did_you_mean(v, words));
                        cx.bad_value("SundialsExtra", a, why);
                        None
                    }
                }
            }
        };
        if let Some(value) = value {
            entries.push(SundialsExtraEntry {
                key: key.to_string(),
                value,
                written: a.attr.value.clone(),
                span: a.attr.span,
                value_span: a.attr.value_span,
            });
        }
    }
    entries
}
