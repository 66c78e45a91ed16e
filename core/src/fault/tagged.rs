//! How the fault enums ([`super::FaultModel`], [`super::FaultSchedule`],
//! [`super::ModelChoice`]) read and write in YAML: a plain name for a
//! variant without parameters (`limp`), a one-key map for one with
//! parameters (`{ weak: 0.3 }`, `{ window: { start: 1, end: 2 } }`).
//!
//! serde_yaml 0.9 reads derived enums only from YAML tags (`!weak 0.3`); these
//! helpers accept the map form, and the tag form too, and write the map form.
//! Unknown names are refused with the list of known ones; parameter structs
//! refuse unknown fields themselves.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Deserializer, EnumAccess, MapAccess, VariantAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

/// Where the parameters of a named variant come from.
pub(crate) trait Params<'de> {
    /// The deserializer's error.
    type Error: de::Error;
    /// Reads the parameters as a `T`.
    fn read<T: Deserialize<'de>>(self) -> Result<T, Self::Error>;
    /// Checks that there are no parameters (`name`, `{ name: ~ }`, `{ name: {} }`).
    fn none(self) -> Result<(), Self::Error>;
}

/// An enum read from a variant name and its parameters.
pub(crate) trait Tagged: Sized {
    /// What the enum is, for error messages ("a fault model").
    const WHAT: &'static str;
    /// The variants' names.
    const NAMES: &'static [&'static str];
    /// The variant `name` with its parameters from `params`.
    fn from_parts<'de, P: Params<'de>>(name: &str, params: P) -> Result<Self, P::Error>;
}

/// Deserializes a [`Tagged`] enum from a name, a one-key map or a YAML tag.
pub(crate) fn deserialize<'de, T: Tagged, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
    d.deserialize_any(TaggedVisitor(PhantomData))
}

/// Serializes a variant as `name` (no parameters) or `{ name: params }`.
pub(crate) fn serialize<S: Serializer, P: Serialize>(
    s: S,
    name: &str,
    params: Option<&P>,
) -> Result<S::Ok, S::Error> {
    match params {
        None => s.serialize_str(name),
        Some(p) => {
            let mut map = s.serialize_map(Some(1))?;
            map.serialize_entry(name, p)?;
            map.end()
        }
    }
}

/// `{}` or `~` as the parameters of a variant that takes none.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Empty {}

/// The parameters of a variant given as a plain name: there are none.
struct NameOnly<'a, E> {
    name: &'a str,
    error: PhantomData<E>,
}

impl<'de, E: de::Error> Params<'de> for NameOnly<'_, E> {
    type Error = E;
    fn read<T: Deserialize<'de>>(self) -> Result<T, E> {
        // Optional parameters (`Option<T>`) read as `None`.
        T::deserialize(de::value::UnitDeserializer::<E>::new()).map_err(|_| {
            E::custom(format_args!(
                "`{}` needs parameters: {{ {}: ... }}",
                self.name, self.name
            ))
        })
    }
    fn none(self) -> Result<(), E> {
        Ok(())
    }
}

struct MapValue<'a, A>(&'a mut A);

impl<'de, A: MapAccess<'de>> Params<'de> for MapValue<'_, A> {
    type Error = A::Error;
    fn read<T: Deserialize<'de>>(self) -> Result<T, A::Error> {
        self.0.next_value()
    }
    fn none(self) -> Result<(), A::Error> {
        self.0.next_value::<Option<Empty>>().map(drop)
    }
}

struct TagValue<V>(V);

impl<'de, V: VariantAccess<'de>> Params<'de> for TagValue<V> {
    type Error = V::Error;
    fn read<T: Deserialize<'de>>(self) -> Result<T, V::Error> {
        self.0.newtype_variant()
    }
    fn none(self) -> Result<(), V::Error> {
        self.0.unit_variant()
    }
}

struct TaggedVisitor<T>(PhantomData<T>);

impl<'de, T: Tagged> Visitor<'de> for TaggedVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "{}: one of {} as a name or a one-key map",
            T::WHAT,
            T::NAMES.join(", ")
        )
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<T, E> {
        T::from_parts(
            v,
            NameOnly {
                name: v,
                error: PhantomData,
            },
        )
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<T, A::Error> {
        let Some(name) = map.next_key::<String>()? else {
            return Err(de::Error::invalid_length(0, &self));
        };
        let value = T::from_parts(&name, MapValue(&mut map))?;
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::custom(format_args!(
                "{} is a map with exactly one key, found `{name}` and `{extra}`",
                T::WHAT
            )));
        }
        Ok(value)
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<T, A::Error> {
        let (name, variant): (String, _) = data.variant()?;
        T::from_parts(&name, TagValue(variant))
    }
}
