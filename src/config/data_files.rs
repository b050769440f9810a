//! Data files an input refers to (`<Waves Type="components" File="sea.csv"/>`): every `File`
//! attribute of an element inside a `<Lib>`. Their text is part of the configuration, keyed
//! by the path as written, so that the objects read it without file I/O (the library does
//! none of its own but [`load_data_files`], native only, which reads them relative to the
//! input file's folder; an embedder without a file system, the wasm package, supplies
//! them with [`DataFiles::insert`]).

use std::collections::BTreeMap;

use super::types::{Element, SimConfig, Span};

/// The text of each data file, by its path as written in the input.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DataFiles {
    files: BTreeMap<String, String>,
}

impl DataFiles {
    /// Give the text of the file written as `path`.
    pub fn insert(&mut self, path: impl Into<String>, text: impl Into<String>) {
        self.files.insert(path.into(), text.into());
    }
    /// The text of the file written as `path`, if it was loaded.
    pub fn get(&self, path: &str) -> Option<&str> {
        self.files.get(path).map(String::as_str)
    }
    /// The message for a file that was not loaded (an input read from text, not from a file).
    pub fn missing(path: &str) -> String {
        format!(
            "the data file '{path}' was not loaded: read the input from its file (`fhsim run FILE`, \
                 Simulation::from_xml_file), which finds it relative to the input's folder, or give its \
                 text with SimConfig::data_files"
        )
    }
}

/// The data files `cfg` refers to: the path as written, and where the value is.
pub fn data_file_refs(cfg: &SimConfig) -> Vec<(String, Span)> {
    fn walk(el: &Element, out: &mut Vec<(String, Span)>) {
        if let Some(a) = el.attr("File") {
            out.push((a.value.trim().to_string(), a.value_span));
        }
        el.children.iter().for_each(|c| walk(c, out));
    }
    let mut out = Vec::new();
    for o in &cfg.objects {
        if let Some(a) = o.params.iter().find(|a| a.name == "File") {
            out.push((a.value.trim().to_string(), a.value_span));
        }
        o.children.iter().for_each(|c| walk(c, &mut out));
    }
    out
}

/// Read the data files `cfg` refers to, each relative to `dir` (the input file's folder)
/// unless absolute, into `cfg.data_files`. An unreadable file is an error at its `File`
/// attribute.
#[cfg(not(target_arch = "wasm32"))]
pub fn load_data_files(cfg: &mut SimConfig, dir: &std::path::Path) -> Result<(), Vec<super::InputError>> {
    let mut errors = Vec::new();
    for (path, span) in data_file_refs(cfg) {
        if cfg.data_files.get(&path).is_some() {
            continue;
        }
        let full = dir.join(&path);
        match std::fs::read_to_string(&full) {
            Ok(text) => cfg.data_files.insert(path, text),
            Err(e) => errors.push(super::InputError::new(
                span,
                format!("cannot read the data file '{path}' (looked for {}): {e}", full.display()),
            )),
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}
