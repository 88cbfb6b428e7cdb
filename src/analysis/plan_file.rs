//! The plan file: a [`Plan`] and, once analysed, its `"coverage"` section.
//!
//! The plan is the planner's (the layer below); its analysis is this
//! layer's, so the file that holds both is a type here. The JSON is the one
//! `terracover plan -o` has always written: the plan's fields with
//! `"coverage"` right after `"via"`. [`Plan::from_json`] still reads any plan
//! file (it passes over the section).

use serde::ser::{self, Impossible, SerializeMap, SerializeStruct};
use serde::{Deserialize, Serialize, Serializer};

use super::CoverageReport;
use crate::plan::{Plan, PlanError};

/// The JSON key the coverage section follows.
const AFTER: &str = "via";
/// The section's own key.
const KEY: &str = "coverage";

/// A plan file as `terracover plan -o` and the viewer write it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFile {
    pub plan: Plan,
    /// The analysis of the plan on the terrain (`terracover plan` fills it;
    /// [`crate::plan::run`] does not, to stay fast).
    pub coverage: Option<CoverageReport>,
}

impl PlanFile {
    pub fn new(plan: Plan, coverage: Option<CoverageReport>) -> PlanFile {
        PlanFile { plan, coverage }
    }

    /// Parses a plan file, checking its format tag and version.
    ///
    /// # Errors
    /// [`PlanError::Geometry`] naming `path` when the text is not a plan
    /// file of this format, or its coverage section does not parse.
    pub fn from_json(text: &str, path: &str) -> Result<PlanFile, PlanError> {
        #[derive(Deserialize)]
        struct Section {
            #[serde(default)]
            coverage: Option<CoverageReport>,
        }
        let plan = Plan::from_json(text, path)?;
        let section: Section = serde_json::from_str(text)
            .map_err(|e| PlanError::Geometry(format!("plan file {path}: {e}")))?;
        Ok(PlanFile::new(plan, section.coverage))
    }
}

impl Serialize for PlanFile {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        // The plan's derived fields go one by one into this map, the section
        // after `via` (whether `via` itself is written or skipped).
        let mut map = serializer.serialize_map(None)?;
        self.plan.serialize(Fields {
            map: &mut map,
            section: self.coverage.as_ref(),
        })?;
        map.end()
    }
}

/// A serializer that takes one struct and writes its fields into `map`,
/// inserting `section` after the field [`AFTER`].
struct Fields<'a, M> {
    map: &'a mut M,
    section: Option<&'a CoverageReport>,
}

impl<M: SerializeMap> Fields<'_, M> {
    fn after(&mut self, key: &'static str) -> Result<(), M::Error> {
        match self.section.take() {
            Some(c) if key == AFTER => self.map.serialize_entry(KEY, c),
            s => {
                self.section = s;
                Ok(())
            }
        }
    }
}

impl<M: SerializeMap> SerializeStruct for Fields<'_, M> {
    type Ok = ();
    type Error = M::Error;

    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), M::Error> {
        self.map.serialize_entry(key, value)?;
        self.after(key)
    }

    fn skip_field(&mut self, key: &'static str) -> Result<(), M::Error> {
        self.after(key)
    }

    fn end(self) -> Result<(), M::Error> {
        match self.section {
            // A plan always has `via`; were it renamed, this says so.
            Some(_) => Err(ser::Error::custom(format!(
                "the plan has no {AFTER:?} field"
            ))),
            None => Ok(()),
        }
    }
}

/// Everything but a struct is refused: a [`Plan`] serialises as one.
macro_rules! not_a_struct {
    ($($name:ident($($arg:ty),*)),* $(,)?) => {
        $(fn $name(self, $(_: $arg),*) -> Result<(), M::Error> {
            Err(ser::Error::custom("a plan serialises as a struct"))
        })*
    };
}

impl<'a, M: SerializeMap> Serializer for Fields<'a, M> {
    type Ok = ();
    type Error = M::Error;
    type SerializeSeq = Impossible<(), M::Error>;
    type SerializeTuple = Impossible<(), M::Error>;
    type SerializeTupleStruct = Impossible<(), M::Error>;
    type SerializeTupleVariant = Impossible<(), M::Error>;
    type SerializeMap = Impossible<(), M::Error>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Impossible<(), M::Error>;

    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, M::Error> {
        Ok(self)
    }

    not_a_struct!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_f32(f32),
        serialize_f64(f64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
        serialize_unit_variant(&'static str, u32, &'static str),
    );

    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<(), M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: &T,
    ) -> Result<(), M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, M::Error> {
        Err(ser::Error::custom("a plan serialises as a struct"))
    }
}
