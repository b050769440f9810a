//! The object libraries a model can use: `LibName` and `SimObject` names mapped to
//! constructors. The built-in objects are the library `base`; a user adds their own library
//! the way FhSim users load theirs, and the same constructor serves the XML input.

use super::environment::Environment;
use super::{cable, cable_network, equations, mass, net_cage, net_panel, rigid_body, spring, wave_probe, SimObject};
use crate::config::{InputError, ObjectConfig};
use std::sync::Arc;

/// Builds an object from its `<Lib>` element and the model's [`Environment`] (read its
/// parameters with [`super::params::ParamReader`], which locates every error).
pub type Constructor = dyn Fn(&ObjectConfig, &Environment) -> Result<Box<dyn SimObject>, Vec<InputError>> + Send + Sync;

#[derive(Clone)]
struct Entry {
    lib: String,
    type_name: String,
    build: Arc<Constructor>,
}

/// `LibName` → `SimObject` → constructor.
///
/// ```
/// use fhsim::objects::{Registry, mass::Mass};
/// let mut registry = Registry::builtin();
/// // A library of one's own: here it only re-exports the point mass under another name.
/// registry.register("mylib", "Ball", |cfg, env| Ok(Box::new(Mass::from_config(cfg, env)?)));
/// assert!(registry.types("mylib").any(|t| t == "Ball"));
/// ```
#[derive(Clone)]
pub struct Registry {
    entries: Vec<Entry>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<String> = self.entries.iter().map(|e| format!("{}:{}", e.lib, e.type_name)).collect();
        f.debug_struct("Registry").field("objects", &names).finish()
    }
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

/// The library of the built-in objects.
pub const BASE: &str = "base";

fn boxed<T: SimObject + 'static>(o: T) -> Box<dyn SimObject> {
    Box::new(o)
}

impl Registry {
    /// No library at all.
    pub fn empty() -> Self {
        Registry { entries: Vec::new() }
    }

    /// The built-in objects, in library `base`.
    pub fn builtin() -> Self {
        let mut r = Registry::empty();
        r.register(BASE, mass::Mass::TYPE_NAME, |c, env| mass::Mass::from_config(c, env).map(boxed));
        r.register(BASE, rigid_body::RigidBody::TYPE_NAME, |c, env| {
            rigid_body::RigidBody::from_config(c, env).map(boxed)
        });
        r.register(BASE, spring::Spring::TYPE_NAME, |c, _| spring::Spring::from_config(c).map(boxed));
        r.register(BASE, cable::Cable::TYPE_NAME, |c, env| cable::Cable::from_config(c, env).map(boxed));
        r.register(BASE, cable_network::CableNetwork::TYPE_NAME, |c, env| {
            cable_network::CableNetwork::from_config(c, env).map(boxed)
        });
        r.register(BASE, net_cage::NetCage::TYPE_NAME, |c, env| net_cage::NetCage::from_config(c, env).map(boxed));
        r.register(BASE, net_panel::NetPanel::TYPE_NAME, |c, env| net_panel::NetPanel::from_config(c, env).map(boxed));
        r.register(BASE, wave_probe::WaveProbe::TYPE_NAME, |c, env| {
            wave_probe::WaveProbe::from_config(c, env).map(boxed)
        });
        r.register(BASE, equations::Equations::TYPE_NAME, |c, _| equations::Equations::from_config(c).map(boxed));
        r
    }

    /// Add (or replace) the constructor of `SimObject="type_name"` in `LibName="lib"`.
    pub fn register<F>(&mut self, lib: &str, type_name: &str, build: F) -> &mut Self
    where
        F: Fn(&ObjectConfig, &Environment) -> Result<Box<dyn SimObject>, Vec<InputError>> + Send + Sync + 'static,
    {
        self.entries.retain(|e| !(e.lib == lib && e.type_name == type_name));
        self.entries.push(Entry { lib: lib.into(), type_name: type_name.into(), build: Arc::new(build) });
        self
    }

    /// The library names, in registration order.
    pub fn libraries(&self) -> Vec<&str> {
        let mut libs: Vec<&str> = Vec::new();
        for e in &self.entries {
            if !libs.contains(&e.lib.as_str()) {
                libs.push(&e.lib);
            }
        }
        libs
    }

    /// The `SimObject` names of library `lib`.
    pub fn types<'a>(&'a self, lib: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.entries.iter().filter(move |e| e.lib == lib).map(|e| e.type_name.as_str())
    }

    /// Build the object a `<Lib>` element describes in the model's environment `env`; an
    /// unknown library or type is an error at its attribute that lists the valid names.
    pub fn build(&self, cfg: &ObjectConfig, env: &Environment) -> Result<Box<dyn SimObject>, Vec<InputError>> {
        let libs = self.libraries();
        if !libs.contains(&cfg.lib_name.as_str()) {
            return Err(vec![InputError::new(
                cfg.lib_name_span,
                format!("unknown LibName '{}'; valid: {}", cfg.lib_name, libs.join(", ")),
            )]);
        }
        match self.entries.iter().find(|e| e.lib == cfg.lib_name && e.type_name == cfg.sim_object) {
            Some(e) => (e.build)(cfg, env),
            None => {
                let types: Vec<&str> = self.types(&cfg.lib_name).collect();
                Err(vec![InputError::new(
                    cfg.sim_object_span,
                    format!("unknown SimObject '{}'; valid: {}", cfg.sim_object, types.join(", ")),
                )])
            }
        }
    }
}
