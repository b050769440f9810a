//! `CableNetwork`: mooring lines joined at junction nodes (bridles, T and psi junctions) as
//! one SimObject, so that the near-tridiagonal structure of the joined lines is one object's.
//!
//! ```xml
//! <Lib LibName="base" SimObject="CableNetwork" Name="Bridle" Diameter="0.1" MassPerLength="150"
//!      EA="5e8" DampingRatio="0.8" Cdn="2.0" Cdt="0.4" Can="1.0">
//!   <End Name="Anchor" Initial="-150,0,50"/>           <!-- inputs PositionAnchor, VelocityAnchor -->
//!   <End Name="Fair1" Initial="0,-5,1"/>               <!-- output ForceFair1 -->
//!   <End Name="Fair2" Initial="0,5,1"/>
//!   <Junction Name="J" Initial="-30,0,20" Mass="500" Volume="0.1"/>
//!   <Line From="Anchor" To="J" Segments="60" Length="130"/>
//!   <Line From="J" To="Fair1" Segments="15" Length="32"/>
//!   <Line From="J" To="Fair2" Segments="15" Length="32" Diameter="0.08" MassPerLength="100"/>
//! </Lib>
//! ```
//!
//! Every line is the `Cable`'s hydrodynamic lumped-mass line (the node law of
//! `objects/line_network/`, MoorDyn's); the `<Lib>`'s line parameters (`Diameter`,
//! `MassPerLength`, `EA`, `BA` or `DampingRatio`, `Cdn`, `Cdt`, `Can`, `Cat`,
//! `FrictionCoefficient`, `FrictionDamping`) are each line's defaults, which a `<Line>` may
//! override. A junction is a free node with its own `Mass` (kg, default 0) and `Volume` (m³,
//! default 0) plus half of every segment that meets it; at most 5 lines meet at a junction.
//! Ends are points given by inputs — `Position<End>` for every end in order, then
//! `Velocity<End>` — and each has the output `Force<End>`, the force the network exerts on it.
//!
//! States: one group `Nodes`, 6 per free node: the interior nodes of each line in `<Line>`
//! order (from `From` to `To`), then the junctions; then `End<Name>` (6) for each end that can
//! part. A `<Line BreakingLoad="N">` parts at its `<End>` points when the force there first
//! exceeds N, as a `Cable` does; each such end is joined by that line alone, and a junction
//! side cannot part (an error). The initial shape: straight lines between
//! the `Initial` points of their ends.

use std::collections::HashMap;

use super::environment::Environment;
use super::line_network::{
    port_ends, ported_network_methods, LineNetwork, LineProps, NodeRef, Segment, MAX_DEGREE, NODE,
};
use super::params::ParamReader;
use super::{Analytical, BreakingLoad, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{Element, InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// The most segments of one network.
pub use super::line_network::MAX_NODES as MAX_SEGMENTS;

/// One `<Line>` as resolved.
#[derive(Clone, Debug)]
struct LineSpec {
    from: NodeRef,
    to: NodeRef,
    segments: usize,
    length: f64,
    props: LineProps,
    /// `BreakingLoad`, N: the line's ends at `<End>` points part when the force there
    /// first exceeds it.
    breaking_load: Option<f64>,
}

/// What the node law is built from, kept so that an end made releasable rebuilds it.
#[derive(Clone, Debug, Default)]
struct Parts {
    n_free: usize,
    segments: Vec<Segment>,
    props: Vec<LineProps>,
    point_masses: Vec<(usize, f64, f64)>,
    env: Environment,
}

/// Lines joined at junctions (see the module documentation).
#[derive(Clone, Debug)]
pub struct CableNetwork {
    sig: Signature,
    network: LineNetwork,
    initial: Vec<[f64; 3]>,
    errors: Vec<ParamError>,
    /// The `<End>` names, in end order.
    end_names: Vec<String>,
    /// The `Initial` point of each end.
    end_initial: Vec<[f64; 3]>,
    parts: Parts,
    /// The ends that can part, sorted: each has a state group `End<Name>`.
    releasable: Vec<usize>,
    /// The ends that part at a load: (end, load N).
    breaking: Vec<(usize, f64)>,
}

/// How a line's internal damping was given.
#[derive(Clone, Copy, Debug, Default)]
struct DampingGiven {
    ba: Option<f64>,
    ratio: Option<f64>,
}

/// The line parameters of the `<Lib>` (`base` None) or of one `<Line>` (defaults `base`).
fn line_props(r: &mut ParamReader<'_>, base: Option<&LineProps>) -> (LineProps, DampingGiven) {
    let nan = LineProps {
        diameter: f64::NAN,
        mass_per_length: f64::NAN,
        ea: f64::NAN,
        ..LineProps::line(1.0, 0.0, 0.0, 0.0, 0.0)
    };
    let d = base.copied().unwrap_or(nan);
    let mut get = |name: &'static str, default: f64| r.f64_opt(name).unwrap_or(default);
    let p = LineProps {
        cdn: get("Cdn", d.cdn),
        cdt: get("Cdt", d.cdt),
        can: get("Can", d.can),
        cat: get("Cat", d.cat),
        friction: get("FrictionCoefficient", d.friction),
        friction_damping: get("FrictionDamping", d.friction_damping),
        ..LineProps::line(
            1.0,
            get("Diameter", d.diameter),
            get("MassPerLength", d.mass_per_length),
            get("EA", d.ea),
            0.0,
        )
    };
    let damping = DampingGiven { ba: r.f64_opt("BA"), ratio: r.f64_opt("DampingRatio") };
    (p, damping)
}

/// A `<Lib>`-like view of a child element, so that its attributes are read (and their
/// errors located) as the object's parameters are.
fn child_config(cfg: &ObjectConfig, el: &Element) -> ObjectConfig {
    ObjectConfig { params: el.attrs.clone(), span: el.span, children: Vec::new(), ..cfg.clone() }
}

impl CableNetwork {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "CableNetwork";

    /// From a `<Lib SimObject="CableNetwork">` element and its children.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        // The children are this object's to read: the reader sees the attributes alone.
        let top = ObjectConfig { children: Vec::new(), ..cfg.clone() };
        let mut r = ParamReader::new(&top);
        let (base, base_damping) = line_props(&mut r, None);
        let mut errors: Vec<InputError> = match r.finish(false) {
            Ok(()) => Vec::new(),
            Err(e) => e,
        };
        let mut names: HashMap<String, NodeRef> = HashMap::new();
        let (mut ends, mut junctions) = (Vec::new(), Vec::new());
        let mut end_initial = Vec::new();
        let mut junction_initial = Vec::new();
        let mut lines = Vec::new();
        let tag = |msg: String| format!("object '{}' ({}): {msg}", cfg.name, Self::TYPE_NAME);

        for el in &cfg.children {
            let c = child_config(cfg, el);
            let mut r = ParamReader::new(&c);
            match el.name.as_str() {
                "End" | "Junction" => {
                    let name = r.text("Name").map(|a| (a.value.trim().to_string(), a.value_span));
                    let initial = r.vec_or("Initial", &[f64::NAN; 3]);
                    let (mass, volume) = if el.name == "Junction" {
                        (r.f64_or("Mass", 0.0), r.f64_or("Volume", 0.0))
                    } else {
                        (0.0, 0.0)
                    };
                    if let Err(mut e) = r.finish(false) {
                        errors.append(&mut e);
                    }
                    let Some((name, span)) = name else {
                        errors.push(InputError::new(el.span, tag(format!("<{}> needs a Name", el.name))));
                        continue;
                    };
                    if initial[0].is_nan() {
                        errors.push(InputError::new(
                            el.span,
                            tag(format!("<{} Name=\"{name}\"> needs Initial=\"x,y,z\"", el.name)),
                        ));
                    }
                    if mass < 0.0 || volume < 0.0 {
                        errors.push(InputError::new(
                            el.span,
                            tag(format!("junction '{name}': Mass and Volume must be ≥ 0")),
                        ));
                    }
                    let node = if el.name == "End" { NodeRef::End(ends.len()) } else { NodeRef::Free(junctions.len()) };
                    if names.insert(name.clone(), node).is_some() {
                        errors.push(InputError::new(span, tag(format!("the name '{name}' is used twice"))));
                    }
                    let p = [initial[0], initial[1], initial[2]];
                    if el.name == "End" {
                        ends.push(name);
                        end_initial.push(p);
                    } else {
                        junctions.push((name, mass, volume));
                        junction_initial.push(p);
                    }
                }
                "Line" => lines.push(el),
                other => errors.push(InputError::new(
                    el.span,
                    tag(format!("unexpected child element <{other}>; valid: End, Junction, Line")),
                )),
            }
        }
        let mut specs = Vec::new();
        for el in lines {
            let c = child_config(cfg, el);
            let mut r = ParamReader::new(&c);
            let end = |r: &mut ParamReader<'_>, key: &'static str| -> Option<NodeRef> {
                let a = r.text(key)?;
                let v = a.value.trim();
                match names.get(v) {
                    Some(n) => Some(*n),
                    None => {
                        let mut valid: Vec<&str> = names.keys().map(|s| s.as_str()).collect();
                        valid.sort_unstable();
                        let span = a.value_span;
                        r.error(
                            span,
                            format!("'{v}' is no End or Junction{}", crate::config::diag::did_you_mean(v, &valid)),
                        );
                        None
                    }
                }
            };
            let from = end(&mut r, "From");
            let to = end(&mut r, "To");
            let segments = r.usize_required("Segments", 1);
            let length = r.f64_required("Length");
            let breaking_load = r.f64_opt("BreakingLoad");
            let (mut props, damping) = line_props(&mut r, Some(&base));
            props.l = length / segments.max(1) as f64;
            // The line's own BA or DampingRatio, else the network's; a ratio ζ gives
            // BA = ζ l √(EA w) (MoorDyn v2's negative BA).
            let from_ratio = |z: f64| z * props.l * (props.ea * props.mass_per_length).sqrt();
            let line_ba = damping.ba.or(damping.ratio.map(from_ratio));
            props.ba = line_ba.or(base_damping.ba).or(base_damping.ratio.map(from_ratio)).unwrap_or(0.0);
            if let Err(mut e) = r.finish(false) {
                errors.append(&mut e);
            }
            match (from, to) {
                (Some(from), Some(to)) if from != to => {
                    specs.push(LineSpec { from, to, segments, length, props, breaking_load })
                }
                (Some(_), Some(_)) => {
                    errors.push(InputError::new(el.span, tag("a line must join two different points".into())))
                }
                _ => {
                    if !el.attrs.iter().any(|a| a.name == "From") || !el.attrs.iter().any(|a| a.name == "To") {
                        errors.push(InputError::new(el.span, tag("<Line> needs From and To".into())));
                    }
                }
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        let net = CableNetwork::build(&cfg.name, &ends, &end_initial, &junctions, &junction_initial, &specs, env);
        if net.errors.is_empty() {
            Ok(net)
        } else {
            Err(net
                .errors
                .iter()
                .map(|e| {
                    InputError::new(cfg.span, format!("object '{}' ({}): {}", cfg.name, Self::TYPE_NAME, e.message))
                })
                .collect())
        }
    }

    fn build(
        name: &str,
        ends: &[String],
        end_initial: &[[f64; 3]],
        junctions: &[(String, f64, f64)],
        junction_initial: &[[f64; 3]],
        lines: &[LineSpec],
        env: &Environment,
    ) -> Self {
        let mut errors = Vec::new();
        for (k, l) in lines.iter().enumerate() {
            let p = &l.props;
            let bad = |v: f64| !(v > 0.0 && v.is_finite());
            if bad(p.diameter) || bad(p.mass_per_length) || bad(p.ea) || bad(l.length) {
                errors.push(ParamError::new(
                    "Diameter",
                    format!("line {k}: Length, Diameter, MassPerLength and EA must be > 0"),
                ));
            }
            if [p.ba, p.cdn, p.cdt, p.can, p.cat, p.friction].iter().any(|v| *v < 0.0) {
                errors.push(ParamError::new(
                    "Cdn",
                    format!("line {k}: BA, Cdn, Cdt, Can, Cat and FrictionCoefficient must be ≥ 0"),
                ));
            }
        }
        let total = lines.iter().fold(0usize, |t, l| t.saturating_add(l.segments));
        if total > MAX_SEGMENTS {
            // Reported before anything of that size is allocated.
            errors.push(ParamError::new("Segments", format!("at most {MAX_SEGMENTS} segments in all, got {total}")));
            let network = LineNetwork::new(0, 0, &[], &[], &[], env);
            let sig = Signature { name: name.into(), states: vec![PortSpec::new("Nodes", 0)], ..Signature::default() };
            return CableNetwork {
                sig,
                network,
                initial: Vec::new(),
                errors,
                end_names: ends.to_vec(),
                end_initial: end_initial.to_vec(),
                parts: Parts::default(),
                releasable: Vec::new(),
                breaking: Vec::new(),
            };
        }
        let breaking = breaking_ends(lines, ends, junctions, &mut errors);
        // Free nodes: each line's interior nodes, then the junctions.
        let n_interior: usize = lines.iter().map(|l| l.segments - 1).sum();
        let junction = |r: NodeRef| match r {
            NodeRef::Free(j) => NodeRef::Free(n_interior + j),
            e => e,
        };
        let mut segments = Vec::new();
        let mut initial = vec![[0.0; 3]; n_interior + junctions.len()];
        let point = |r: NodeRef| match r {
            NodeRef::Free(j) => junction_initial[j],
            NodeRef::End(k) => end_initial[k],
        };
        let mut next = 0;
        for (k, l) in lines.iter().enumerate() {
            let (a, b) = (point(l.from), point(l.to));
            let node = |i: usize| match i {
                0 => junction(l.from),
                i if i == l.segments => junction(l.to),
                i => NodeRef::Free(next + i - 1),
            };
            for i in 0..l.segments {
                segments.push(Segment { a: node(i), b: node(i + 1), props: k });
            }
            for i in 1..l.segments {
                let s = i as f64 / l.segments as f64;
                initial[next + i - 1] = std::array::from_fn(|c| a[c] + s * (b[c] - a[c]));
            }
            next += l.segments - 1;
        }
        for (j, p) in junction_initial.iter().enumerate() {
            initial[n_interior + j] = *p;
        }
        let mut degree = vec![0usize; initial.len()];
        for s in &segments {
            for r in [s.a, s.b] {
                if let NodeRef::Free(i) = r {
                    degree[i] += 1;
                }
            }
        }
        for (j, (jname, _, _)) in junctions.iter().enumerate() {
            let d = degree[n_interior + j];
            if d == 0 || d > MAX_DEGREE {
                errors.push(ParamError::new(
                    "Line",
                    format!("junction '{jname}' joins {d} lines; 1 to {MAX_DEGREE} may meet there"),
                ));
            }
        }
        let props: Vec<LineProps> = lines.iter().map(|l| l.props).collect();
        let point_masses: Vec<(usize, f64, f64)> = junctions
            .iter()
            .enumerate()
            .map(|(j, (_, m, v))| (n_interior + j, *m, (*m - env.water_density * v) * env.gravity))
            .collect();
        let parts = if errors.is_empty() {
            Parts { n_free: initial.len(), segments, props, point_masses, env: env.clone() }
        } else {
            Parts { env: env.clone(), ..Parts::default() }
        };
        let mut inputs: Vec<PortSpec> = ends.iter().map(|e| PortSpec::new(format!("Position{e}"), 3)).collect();
        inputs.extend(ends.iter().map(|e| PortSpec::new(format!("Velocity{e}"), 3)));
        let outputs = ends.iter().map(|e| PortSpec::new(format!("Force{e}"), 3)).collect();
        let releasable = breaking.iter().map(|&(k, _)| k).collect();
        CableNetwork {
            sig: Signature { name: name.into(), states: Vec::new(), inputs, outputs },
            network: LineNetwork::new(0, 0, &[], &[], &[], env),
            initial,
            errors,
            end_names: ends.to_vec(),
            end_initial: end_initial.to_vec(),
            parts,
            releasable,
            breaking,
        }
        .rebuild()
    }

    /// The node law and the state groups from the parts and the releasable ends.
    fn rebuild(mut self) -> Self {
        let p = &self.parts;
        let n_ends = if p.segments.is_empty() { 0 } else { self.end_names.len() };
        let releasable: &[usize] = if n_ends == 0 { &[] } else { &self.releasable };
        self.network =
            LineNetwork::with_releasable(p.n_free, n_ends, &p.segments, &p.props, &p.point_masses, &p.env, releasable);
        self.sig.states = vec![PortSpec::new("Nodes", NODE * p.n_free)];
        // A parted end's node: dormant until it parts (`LineNetwork::with_releasable`).
        let names = &self.end_names;
        self.sig.states.extend(releasable.iter().map(|&k| PortSpec::new(format!("End{}", names[k]), NODE)));
        self
    }
}

/// The ends that part at a load, from the lines' `BreakingLoad`s: (end, load), sorted. A
/// line's end at a junction cannot part, nor an end that other lines share (each is an
/// error in `errors`).
fn breaking_ends(
    lines: &[LineSpec],
    ends: &[String],
    junctions: &[(String, f64, f64)],
    errors: &mut Vec<ParamError>,
) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::new();
    for (k, l) in lines.iter().enumerate() {
        let Some(load) = l.breaking_load else { continue };
        if !(load > 0.0 && load.is_finite()) {
            errors.push(ParamError::new("BreakingLoad", format!("line {k}: 'BreakingLoad' must be > 0, got {load}")));
            continue;
        }
        for r in [l.from, l.to] {
            match r {
                NodeRef::Free(j) => errors.push(ParamError::new(
                    "BreakingLoad",
                    format!(
                        "line {k}: BreakingLoad on a line that ends at junction '{}': only ends at <End> points \
                         can part (model the junction side as an <End> on a body)",
                        junctions[j].0
                    ),
                )),
                NodeRef::End(e) => {
                    let shared = lines.iter().filter(|m| m.from == r || m.to == r).count() > 1;
                    if shared {
                        errors.push(ParamError::new(
                            "BreakingLoad",
                            format!("line {k}: end '{}' is shared by other lines; a breaking end joins one", ends[e]),
                        ));
                    } else {
                        out.push((e, load));
                    }
                }
            }
        }
    }
    out.sort_by_key(|b| b.0);
    out
}

impl SimObject for CableNetwork {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }
    fn check(&self) -> Vec<ParamError> {
        self.errors.clone()
    }

    fn default_initial_state(&self, group: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        if group > 0 {
            // A dormant end node sits at its end's initial point (it moves once it parts).
            x0[..3].copy_from_slice(&self.end_initial[self.releasable[group - 1]]);
            return true;
        }
        for (node, p) in x0.chunks_exact_mut(NODE).zip(&self.initial) {
            node[..3].copy_from_slice(p);
        }
        true
    }

    fn releasable_ends(&self) -> Vec<String> {
        self.releasable.iter().map(|&k| self.end_names[k].clone()).collect()
    }

    fn allow_release(&mut self, end: &str) -> Result<(), String> {
        let Some(k) = self.end_names.iter().position(|n| n == end) else {
            let names: Vec<&str> = self.end_names.iter().map(|s| s.as_str()).collect();
            return Err(format!(
                "'{end}' is no <End> of '{}'{}",
                self.name(),
                crate::config::diag::did_you_mean(end, &names)
            ));
        };
        if !self.releasable.contains(&k) {
            self.releasable.push(k);
            self.releasable.sort_unstable();
            *self = self.clone().rebuild();
        }
        Ok(())
    }

    fn breaking_loads(&self) -> Vec<BreakingLoad> {
        self.breaking.iter().map(|&(k, load)| BreakingLoad { end: self.end_names[k].clone(), port: k, load }).collect()
    }

    fn save_run_state(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::{Persist, Value};
        Value::Record(vec![("released".into(), self.network.released().to_vec().save())])
    }

    fn load_run_state(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        let (name, v) = crate::checkpoint::persist::Fields::of(saved, &["released"])?.next_value();
        self.network.load_released(v).map_err(|e| e.within(name))
    }

    fn release(&mut self, end: &str, e: &Eval<'_>, x: &mut [f64]) -> bool {
        let Some(k) = self.end_names.iter().position(|n| n == end) else { return false };
        let at = port_ends(e, self.network.n_ends())(k);
        self.network.release(k, at, x)
    }

    ported_network_methods!(Line);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Attr, Span};
    use crate::objects::cable::Cable;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    fn element(name: &str, attrs: &[(&str, &str)]) -> Element {
        let span = Span { line: 2, col: 3 };
        let attrs = attrs.iter().map(|&(n, v)| Attr::new(n, v, span, span)).collect();
        Element { name: name.into(), span, attrs, children: Vec::new() }
    }

    const LINE: [(&str, &str); 8] = [
        ("Diameter", "0.1"),
        ("MassPerLength", "150"),
        ("EA", "5e6"),
        ("DampingRatio", "0.5"),
        ("Cdn", "1.2"),
        ("Cdt", "0.3"),
        ("Can", "1.0"),
        ("Cat", "0.2"),
    ];

    fn network(children: Vec<Element>, env: &Environment) -> Result<CableNetwork, Vec<InputError>> {
        let mut cfg = object_config(CableNetwork::TYPE_NAME, "N", &LINE);
        cfg.children = children;
        CableNetwork::from_config(&cfg, env)
    }

    /// Three lines meeting at a junction of 200 kg; ends at A, B, C.
    fn psi(env: &Environment) -> CableNetwork {
        network(
            vec![
                element("End", &[("Name", "A"), ("Initial", "-30,0,20")]),
                element("End", &[("Name", "B"), ("Initial", "0,-5,1")]),
                element("End", &[("Name", "C"), ("Initial", "0,5,1")]),
                element("Junction", &[("Name", "J"), ("Initial", "-8,0,8"), ("Mass", "200"), ("Volume", "0.02")]),
                element("Line", &[("From", "A"), ("To", "J"), ("Segments", "4"), ("Length", "26")]),
                element("Line", &[("From", "J"), ("To", "B"), ("Segments", "3"), ("Length", "12"), ("EA", "2e6")]),
                element("Line", &[("From", "J"), ("To", "C"), ("Segments", "1"), ("Length", "12"), ("BA", "3")]),
            ],
            env,
        )
        .unwrap()
    }

    #[test]
    fn junction_derivatives_match_differences() {
        let env = Environment::default().depth(15.0).current([0.4, 0.1, 0.0]);
        let net = psi(&env);
        assert_eq!(net.n_states(), 6 * (3 + 2 + 1));
        let mut rng = TestRng::new(9);
        for _ in 0..4 {
            let mut x = vec![0.0; net.n_states()];
            net.default_initial_state(0, &mut x);
            for (k, v) in x.iter_mut().enumerate() {
                *v += if k % 6 < 3 { rng.uniform(-0.5, 0.5) } else { rng.uniform(-1.0, 1.0) };
            }
            let mut u = vec![-30.0, 0.0, 20.0, 0.0, -5.0, 1.0, 0.0, 5.0, 1.0];
            u.extend(rng.vec(9, -0.5, 0.5));
            check_derivatives(&net, 0.0, &x, &u).assert_exact(1e-5);
        }
    }

    /// One line from end A to end B is the `Cable` of the same parameters: the same rates.
    #[test]
    fn a_single_line_is_the_cable() {
        let env =
            Environment::default().depth(30.0).current_profile(vec![(0.0, [0.5, 0.0, 0.0]), (30.0, [0.1, 0.1, 0.0])]);
        let net = network(
            vec![
                element("End", &[("Name", "A"), ("Initial", "0,0,30")]),
                element("End", &[("Name", "B"), ("Initial", "25,0,2")]),
                element("Line", &[("From", "A"), ("To", "B"), ("Segments", "8"), ("Length", "40")]),
            ],
            &env,
        )
        .unwrap();
        let mut params = LINE.to_vec();
        params.extend([("Segments", "8"), ("Length", "40")]);
        let cable = Cable::from_config(&object_config(Cable::TYPE_NAME, "C", &params), &env).unwrap();
        let mut rng = TestRng::new(4);
        let x: Vec<f64> = (0..net.n_states()).map(|k| (k / 6) as f64 * 3.0 + rng.uniform(-1.0, 1.0)).collect();
        let u = rng.vec(12, -1.0, 1.0);
        let e = Eval { t: 0.0, x: &x, u: Inputs::new(&u, &[0, 3, 6, 9, 12]) };
        let (mut a, mut b) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        net.ode(&e, &mut a);
        cable.ode(&e, &mut b);
        assert_eq!(a, b);
    }

    /// A single line with a `BreakingLoad` parts like the `Cable` with one: the same rates
    /// before and after its end B parts; a line that ends at a junction cannot part.
    #[test]
    fn a_breaking_line_parts_like_the_cable() {
        let env = Environment::default().depth(30.0).current([0.5, 0.1, 0.0]);
        let line = |extra: &[(&'static str, &'static str)]| {
            let mut a = vec![("From", "A"), ("To", "B"), ("Segments", "8"), ("Length", "40")];
            a.extend_from_slice(extra);
            element("Line", &a)
        };
        let ends = || {
            vec![
                element("End", &[("Name", "A"), ("Initial", "0,0,30")]),
                element("End", &[("Name", "B"), ("Initial", "25,0,2")]),
            ]
        };
        let mut children = ends();
        children.push(line(&[("BreakingLoad", "5e4")]));
        let mut net = network(children, &env).unwrap();
        let mut params = LINE.to_vec();
        params.extend([("Segments", "8"), ("Length", "40"), ("BreakingLoad", "5e4")]);
        let mut cable = Cable::from_config(&object_config(Cable::TYPE_NAME, "C", &params), &env).unwrap();
        assert_eq!((net.releasable_ends(), net.n_states()), (cable.releasable_ends(), cable.n_states()));
        assert_eq!(net.breaking_loads(), cable.breaking_loads());
        let mut rng = TestRng::new(6);
        let mut x: Vec<f64> = (0..net.n_states()).map(|k| (k / 6) as f64 * 3.0 + rng.uniform(-1.0, 1.0)).collect();
        let u = rng.vec(12, -1.0, 1.0);
        let offsets = [0, 3, 6, 9, 12];
        let rates = |o: &dyn SimObject, x: &[f64]| {
            let mut dx = vec![0.0; x.len()];
            o.ode(&Eval { t: 0.0, x, u: Inputs::new(&u, &offsets) }, &mut dx);
            dx
        };
        assert_eq!(rates(&net, &x), rates(&cable, &x));
        let before = x.clone();
        let e = Eval { t: 0.0, x: &before, u: Inputs::new(&u, &offsets) };
        let mut y = x.clone();
        assert!(net.release("B", &e, &mut x) && cable.release("B", &e, &mut y));
        assert_eq!(x, y);
        assert_eq!(rates(&net, &x), rates(&cable, &x));
        check_derivatives(&net, 0.0, &x, &u).assert_ok(1e-5);
        // A junction's side cannot part.
        let junction = vec![
            element("End", &[("Name", "A"), ("Initial", "0,0,30")]),
            element("Junction", &[("Name", "J"), ("Initial", "10,0,20")]),
            element("End", &[("Name", "B"), ("Initial", "25,0,2")]),
            element(
                "Line",
                &[("From", "A"), ("To", "J"), ("Segments", "3"), ("Length", "15"), ("BreakingLoad", "1e4")],
            ),
            element("Line", &[("From", "J"), ("To", "B"), ("Segments", "3"), ("Length", "20")]),
        ];
        let m: Vec<String> = network(junction, &env).unwrap_err().iter().map(|e| e.message.clone()).collect();
        assert!(m.iter().any(|m| m.contains("ends at junction 'J'")), "{m:?}");
    }

    #[test]
    fn bad_networks_are_reported() {
        let env = Environment::default();
        let msg = |c: Vec<Element>| {
            network(c, &env).unwrap_err().iter().map(|e| e.message.clone()).collect::<Vec<_>>().join("\n")
        };
        let m = msg(vec![
            element("End", &[("Name", "A"), ("Initial", "0,0,0")]),
            element("Line", &[("From", "A"), ("To", "Bb"), ("Segments", "3"), ("Length", "3")]),
            element("End", &[("Name", "B"), ("Initial", "1,0,0")]),
        ]);
        assert!(m.contains("'Bb' is no End or Junction; did you mean 'B'?"), "{m}");
        let m = msg(vec![element("Knot", &[])]);
        assert!(m.contains("unexpected child element <Knot>"), "{m}");
        let m = msg(vec![
            element("End", &[("Name", "A"), ("Initial", "0,0,0")]),
            element("Junction", &[("Name", "J"), ("Initial", "1,0,0")]),
        ]);
        assert!(m.contains("junction 'J' joins 0 lines"), "{m}");
    }
}
