//! The saved state of one part of a run (an integrator, its linear system, the root search,
//! an object) as a tree of named values, and [`Persist`], which each part implements to
//! save itself into one and to load itself back from one.
//!
//! A part that is loaded was built from the same configuration as the one that was saved
//! (the checkpoint's model hash says so), so its buffers already have their sizes: loading
//! checks every name and every length against the live part and fails with the path of the
//! first difference instead of resizing anything.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A saved value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// A number, bit for bit.
    F64(f64),
    /// A counter or an index.
    U64(u64),
    /// A signed integer.
    I64(i64),
    /// A flag.
    Bool(bool),
    /// A buffer of numbers.
    F64s(Vec<f64>),
    /// A buffer of flags.
    Bools(Vec<bool>),
    /// A buffer of integers.
    I64s(Vec<i64>),
    /// An absent optional part.
    None,
    /// A present optional part.
    Some(Box<Value>),
    /// Parts in order.
    List(Vec<Value>),
    /// Named parts in order.
    Record(Vec<(String, Value)>),
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::F64(_) => "a number",
            Value::U64(_) => "a counter",
            Value::I64(_) => "an integer",
            Value::Bool(_) => "a flag",
            Value::F64s(_) => "numbers",
            Value::Bools(_) => "flags",
            Value::I64s(_) => "integers",
            Value::None | Value::Some(_) => "an optional part",
            Value::List(_) => "a list",
            Value::Record(_) => "a record",
        }
    }

    /// An empty record (a part with nothing to save).
    pub fn empty() -> Value {
        Value::Record(Vec::new())
    }
}

/// A saved state that does not fit the part it is loaded into.
#[derive(Clone, Debug, Error, PartialEq)]
#[error("{path}: {reason}")]
pub struct PersistError {
    /// Where in the saved tree (`integrator.core.zn`).
    pub path: String,
    /// What does not fit.
    pub reason: String,
}

impl PersistError {
    /// A mismatch at the current node.
    pub fn new(reason: impl Into<String>) -> Self {
        PersistError { path: String::new(), reason: reason.into() }
    }

    /// The same error seen from the parent node `name`.
    pub fn within(mut self, name: &str) -> Self {
        self.path = if self.path.is_empty() { name.to_string() } else { format!("{name}.{}", self.path) };
        self
    }

    fn expected(what: &str, v: &Value) -> Self {
        PersistError::new(format!("expected {what}, found {}", v.kind()))
    }
}

/// A part of a run that saves its state into a [`Value`] and loads it back.
pub trait Persist {
    /// The state as a value.
    fn save(&self) -> Value;
    /// Take the state `v` (saved from a part built the same way).
    fn load(&mut self, v: &Value) -> Result<(), PersistError>;
}

/// The fields of a saved record, read in the order a part expects them.
pub struct Fields<'v> {
    entries: std::slice::Iter<'v, (String, Value)>,
}

impl<'v> Fields<'v> {
    /// The record `v`, whose field names must be `names` in this order.
    pub fn of(v: &'v Value, names: &[&str]) -> Result<Self, PersistError> {
        let Value::Record(entries) = v else { return Err(PersistError::expected("a record", v)) };
        if entries.len() != names.len() || entries.iter().zip(names).any(|((a, _), b)| a != b) {
            let found: Vec<&str> = entries.iter().map(|(n, _)| n.as_str()).collect();
            return Err(PersistError::new(format!("fields [{}], expected [{}]", found.join(", "), names.join(", "))));
        }
        Ok(Fields { entries: entries.iter() })
    }

    /// The next field's name and value.
    pub fn next_value(&mut self) -> (&'v str, &'v Value) {
        let (name, value) = self.entries.next().expect("Fields::of checked the count");
        (name, value)
    }

    /// Load the next field into `target`; an error names the field.
    pub fn load_into<T: Persist + ?Sized>(&mut self, target: &mut T) -> Result<(), PersistError> {
        let (name, value) = self.next_value();
        target.load(value).map_err(|e| e.within(name))
    }
}

/// `Persist` for a struct by the fields that carry its state from one step to the next
/// (its options and its scratch that is written before it is read are left out).
#[macro_export]
#[doc(hidden)]
macro_rules! persist_fields {
    ($ty:ty { $($field:ident),* $(,)? }) => {
        impl $crate::checkpoint::Persist for $ty {
            fn save(&self) -> $crate::checkpoint::Value {
                $crate::checkpoint::Value::Record(vec![
                    $((stringify!($field).to_string(), $crate::checkpoint::Persist::save(&self.$field))),*
                ])
            }
            fn load(&mut self, v: &$crate::checkpoint::Value) -> Result<(), $crate::checkpoint::PersistError> {
                #[allow(unused_mut, unused_variables)]
                let mut fields = $crate::checkpoint::persist::Fields::of(v, &[$(stringify!($field)),*])?;
                $( fields.load_into(&mut self.$field)?; )*
                Ok(())
            }
        }
    };
}

/// `Persist` for a fieldless enum by the index of its variant.
#[macro_export]
#[doc(hidden)]
macro_rules! persist_enum {
    ($ty:ty { $($variant:ident),* $(,)? }) => {
        impl $crate::checkpoint::Persist for $ty {
            fn save(&self) -> $crate::checkpoint::Value {
                let all = [$(<$ty>::$variant),*];
                $crate::checkpoint::Value::U64(all.iter().position(|v| v == self).expect("every variant is listed") as u64)
            }
            fn load(&mut self, v: &$crate::checkpoint::Value) -> Result<(), $crate::checkpoint::PersistError> {
                let all = [$(<$ty>::$variant),*];
                let mut k = 0usize;
                $crate::checkpoint::Persist::load(&mut k, v)?;
                *self = *all.get(k).ok_or_else(|| $crate::checkpoint::PersistError::new(format!("no variant {k}")))?;
                Ok(())
            }
        }
    };
}

/// `Persist` for a scalar held as one variant of [`Value`].
macro_rules! persist_scalar {
    ($($t:ty => $variant:ident, $what:literal);* $(;)?) => {$(
        impl Persist for $t {
            fn save(&self) -> Value {
                Value::$variant(*self)
            }
            fn load(&mut self, v: &Value) -> Result<(), PersistError> {
                match v {
                    Value::$variant(x) => {
                        *self = *x;
                        Ok(())
                    }
                    _ => Err(PersistError::expected($what, v)),
                }
            }
        }
    )*};
}
persist_scalar!(f64 => F64, "a number"; u64 => U64, "a counter"; bool => Bool, "a flag");

macro_rules! persist_unsigned {
    ($($t:ty),*) => {$(
        impl Persist for $t {
            fn save(&self) -> Value {
                Value::U64(*self as u64)
            }
            fn load(&mut self, v: &Value) -> Result<(), PersistError> {
                let mut x = 0u64;
                x.load(v)?;
                *self = <$t>::try_from(x).map_err(|_| PersistError::new(format!("{x} is out of range")))?;
                Ok(())
            }
        }
    )*};
}
persist_unsigned!(u32, usize);

impl Persist for i32 {
    fn save(&self) -> Value {
        Value::I64(*self as i64)
    }
    fn load(&mut self, v: &Value) -> Result<(), PersistError> {
        match v {
            Value::I64(x) => {
                *self = i32::try_from(*x).map_err(|_| PersistError::new(format!("{x} is out of range")))?;
                Ok(())
            }
            _ => Err(PersistError::expected("an integer", v)),
        }
    }
}

fn same_length(found: usize, expected: usize) -> Result<(), PersistError> {
    if found == expected {
        Ok(())
    } else {
        Err(PersistError::new(format!("{found} values where this run has {expected}")))
    }
}

/// `Persist` for a buffer of fixed length (and its `Vec`) held as one variant of [`Value`].
macro_rules! persist_buffer {
    ($($t:ty => $variant:ident, $what:literal);* $(;)?) => {$(
        impl Persist for [$t] {
            fn save(&self) -> Value {
                Value::$variant(self.to_vec())
            }
            fn load(&mut self, v: &Value) -> Result<(), PersistError> {
                match v {
                    Value::$variant(x) => {
                        same_length(x.len(), self.len())?;
                        self.copy_from_slice(x);
                        Ok(())
                    }
                    _ => Err(PersistError::expected($what, v)),
                }
            }
        }

        impl Persist for Vec<$t> {
            fn save(&self) -> Value {
                self.as_slice().save()
            }
            fn load(&mut self, v: &Value) -> Result<(), PersistError> {
                self.as_mut_slice().load(v)
            }
        }
    )*};
}
persist_buffer!(f64 => F64s, "numbers"; bool => Bools, "flags");

impl<const N: usize> Persist for [f64; N] {
    fn save(&self) -> Value {
        self.as_slice().save()
    }
    fn load(&mut self, v: &Value) -> Result<(), PersistError> {
        self.as_mut_slice().load(v)
    }
}

impl<const N: usize, const M: usize> Persist for [[f64; M]; N] {
    fn save(&self) -> Value {
        Value::F64s(self.iter().flatten().copied().collect())
    }
    fn load(&mut self, v: &Value) -> Result<(), PersistError> {
        match v {
            Value::F64s(x) => {
                same_length(x.len(), N * M)?;
                for (row, chunk) in self.iter_mut().zip(x.chunks_exact(M)) {
                    row.copy_from_slice(chunk);
                }
                Ok(())
            }
            _ => Err(PersistError::expected("numbers", v)),
        }
    }
}

macro_rules! persist_int_vec {
    ($($t:ty),*) => {$(
        impl Persist for Vec<$t> {
            fn save(&self) -> Value {
                Value::I64s(self.iter().map(|&k| k as i64).collect())
            }
            fn load(&mut self, v: &Value) -> Result<(), PersistError> {
                match v {
                    Value::I64s(x) => {
                        same_length(x.len(), self.len())?;
                        for (d, &s) in self.iter_mut().zip(x) {
                            *d = <$t>::try_from(s).map_err(|_| PersistError::new(format!("{s} is out of range")))?;
                        }
                        Ok(())
                    }
                    _ => Err(PersistError::expected("integers", v)),
                }
            }
        }
    )*};
}
persist_int_vec!(i32, usize);

impl Persist for Vec<Vec<f64>> {
    fn save(&self) -> Value {
        Value::List(self.iter().map(|v| v.save()).collect())
    }
    fn load(&mut self, v: &Value) -> Result<(), PersistError> {
        match v {
            Value::List(x) => {
                same_length(x.len(), self.len())?;
                for (k, (d, s)) in self.iter_mut().zip(x).enumerate() {
                    d.load(s).map_err(|e| e.within(&k.to_string()))?;
                }
                Ok(())
            }
            _ => Err(PersistError::expected("a list", v)),
        }
    }
}

/// An optional part of a part built from the configuration (a linear system, stability
/// limit detection): present in the saved run exactly when it is present here.
impl<T: Persist> Persist for Option<T> {
    fn save(&self) -> Value {
        match self {
            Some(x) => Value::Some(Box::new(x.save())),
            None => Value::None,
        }
    }
    fn load(&mut self, v: &Value) -> Result<(), PersistError> {
        match (v, self) {
            (Value::None, None) => Ok(()),
            (Value::Some(inner), Some(x)) => x.load(inner),
            (Value::None | Value::Some(_), _) => Err(PersistError::new("present in one of the two runs only")),
            _ => Err(PersistError::expected("an optional part", v)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Default, Debug, PartialEq)]
    struct Part {
        t: f64,
        q: usize,
        zn: Vec<f64>,
        flags: Vec<bool>,
        opt: Option<f64>,
        scratch: f64,
    }
    persist_fields!(Part { t, q, zn, flags, opt });

    #[test]
    fn a_record_round_trips_bit_for_bit_and_leaves_scratch_alone() {
        let a = Part {
            t: 0.1 + 0.2,
            q: 3,
            zn: vec![-0.0, f64::MIN_POSITIVE],
            flags: vec![true],
            opt: Some(2.5),
            scratch: 1.0,
        };
        let mut b = Part { zn: vec![0.0; 2], flags: vec![false], opt: Some(0.0), scratch: 7.0, ..Part::default() };
        b.load(&a.save()).unwrap();
        assert_eq!(b.t.to_bits(), a.t.to_bits());
        assert_eq!(b.zn[0].to_bits(), (-0.0f64).to_bits());
        assert_eq!((b.q, b.flags.clone(), b.opt, b.scratch), (3, vec![true], Some(2.5), 7.0));
    }

    #[test]
    fn a_mismatch_names_its_path() {
        let a = Part { zn: vec![1.0; 3], flags: vec![true], ..Part::default() };
        let mut b = Part { zn: vec![0.0; 2], flags: vec![false], ..Part::default() };
        let e = b.load(&a.save()).unwrap_err();
        assert_eq!(e.path, "zn");
        assert!(e.reason.contains("3 values where this run has 2"), "{e}");
        let e = b.load(&Value::Record(vec![("t".into(), Value::F64(1.0))])).unwrap_err();
        assert!(e.reason.contains("expected [t, q, zn, flags, opt]"), "{e}");
    }
}
