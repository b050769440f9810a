//! Settings applied on top of an input file's `<Integrator>` and its objects' parameters
//! before it is read: how `fhsim compare` and `fhsim ensemble` turn one model file into many
//! runs through the very path `fhsim run` takes, so that every check a run makes is made on
//! each variant.
//!
//! An attribute set here carries no position in the file (line 0): an error about it is
//! printed without one, prefixed by whatever names the override (a comparison's setup).

use super::types::{Attr, Span};
use super::xml::{XAttr, XElement};

/// Changes to `<SIMULATION>/<Integrator>` and its children, and to objects' parameters.
/// Removals are applied first, then the attributes are set (replacing a value the file
/// gives, or added; a missing child element is created).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Overrides {
    /// `(object, child elements, attribute, value)`: the attribute of the `<Lib>` named
    /// `object` under `<OBJECTS>`, or of its child element along the path (`["Waves"]`).
    pub objects: Vec<(String, Vec<String>, String, String)>,
    /// Children of `<Integrator>` to delete (`"SundialsExtra"`), or with an attribute name,
    /// one attribute of `<Integrator>` (`"Integrator"`) or of a child.
    pub remove: Vec<(String, Option<String>)>,
    /// `(element, attribute, value)`: `element` is `"Integrator"` or the name of one of its
    /// children (`"LinearSolver"`, `"Tolerances"`, …).
    pub set: Vec<(String, String, String)>,
}

impl Overrides {
    /// No changes.
    pub fn new() -> Self {
        Self::default()
    }
    /// Sets `element`'s attribute `name` to `value`.
    pub fn set(&mut self, element: &str, name: &str, value: impl Into<String>) -> &mut Self {
        self.set.push((element.to_string(), name.to_string(), value.into()));
        self
    }
    /// Deletes the child element `element` of `<Integrator>`.
    pub fn remove_element(&mut self, element: &str) -> &mut Self {
        self.remove.push((element.to_string(), None));
        self
    }
    /// Deletes the attribute `name` of `element` (`"Integrator"` or one of its children).
    pub fn remove_attr(&mut self, element: &str, name: &str) -> &mut Self {
        self.remove.push((element.to_string(), Some(name.to_string())));
        self
    }
    /// Sets the parameter `name` of the object `object` (of its child element along `path`,
    /// created when missing) to `value`.
    pub fn set_object(&mut self, object: &str, path: &[&str], name: &str, value: impl Into<String>) -> &mut Self {
        let path = path.iter().map(|p| p.to_string()).collect();
        self.objects.push((object.to_string(), path, name.to_string(), value.into()));
        self
    }

    /// Whether there is nothing to change.
    pub fn is_empty(&self) -> bool {
        self.remove.is_empty() && self.set.is_empty() && self.objects.is_empty()
    }

    /// The objects' parameters; an object that is not in the file is left alone (the checks of
    /// the ensemble's cases name it).
    fn apply_objects(&self, root: &mut XElement) {
        let Some(objects) = root.children.iter_mut().find(|c| c.name == "OBJECTS") else { return };
        for (object, path, name, value) in &self.objects {
            let named = |e: &XElement| e.name == "Lib" && e.attr("Name").is_some_and(|a| a.attr.value.trim() == object);
            let Some(mut target) = objects.children.iter_mut().find(|e| named(e)) else { continue };
            for child in path {
                let at = match target.children.iter().position(|c| c.name == *child) {
                    Some(i) => i,
                    None => {
                        target.children.push(new_element(child));
                        target.children.len() - 1
                    }
                };
                target = &mut target.children[at];
            }
            set_attr(target, name, value);
        }
    }

    /// Applies the changes to the document's `<Integrator>`; a document without one is left
    /// as it is (reading it reports the missing element).
    pub(crate) fn apply(&self, root: &mut XElement) {
        self.apply_objects(root);
        let Some(integrator) = root
            .children
            .iter_mut()
            .find(|c| c.name == "SIMULATION")
            .and_then(|s| s.children.iter_mut().find(|c| c.name == "Integrator"))
        else {
            return;
        };
        for (element, attr) in &self.remove {
            match (element.as_str(), attr) {
                ("Integrator", Some(a)) => integrator.attrs.retain(|x| x.attr.name != *a),
                (child, Some(a)) => {
                    for c in integrator.children.iter_mut().filter(|c| c.name == child) {
                        c.attrs.retain(|x| x.attr.name != *a);
                    }
                }
                (child, None) => integrator.children.retain(|c| c.name != child),
            }
        }
        for (element, name, value) in &self.set {
            let target = if element == "Integrator" {
                &mut *integrator
            } else {
                let at = match integrator.children.iter().position(|c| c.name == *element) {
                    Some(i) => i,
                    None => {
                        integrator.children.push(new_element(element));
                        integrator.children.len() - 1
                    }
                };
                &mut integrator.children[at]
            };
            set_attr(target, name, value);
        }
    }
}

fn new_element(name: &str) -> XElement {
    XElement { name: name.to_string(), span: Span::default(), attrs: Vec::new(), children: Vec::new() }
}

/// `target`'s attribute `name` set to `value` (replaced, or added).
fn set_attr(target: &mut XElement, name: &str, value: &str) {
    let attr = XAttr {
        attr: Attr::new(name.to_string(), value.to_string(), Span::default(), Span::default()),
        value_offset: 0,
        // Positions inside the value cannot map onto the file: errors point at the value as a
        // whole (line 0, no position).
        exact: false,
    };
    match target.attrs.iter_mut().find(|a| a.attr.name == name) {
        Some(existing) => *existing = attr,
        None => target.attrs.push(attr),
    }
}
