//! The wire layout of a message struct, read from its `Serialize` impl.
//!
//! [`shape_of`] serializes a value into a [`Shape`]: the struct's fields in
//! serialization order (the CDR order), each with its type. Tests use it to
//! check the Rust structs against the `.msg` files, so the two cannot drift.
//! Sequences of the `Default` value are empty, so their element type is only
//! known when the value holds at least one element.

use serde::ser::{self, Serialize};

/// The serialized layout of a value.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// `bool`.
    Bool,
    /// `int8`.
    I8,
    /// `int16`.
    I16,
    /// `int32`.
    I32,
    /// `int64`.
    I64,
    /// `uint8` / `byte` / `char`.
    U8,
    /// `uint16`.
    U16,
    /// `uint32`.
    U32,
    /// `uint64`.
    U64,
    /// `float32`.
    F32,
    /// `float64`.
    F64,
    /// `string`.
    String,
    /// A nested message: the Rust struct's name and its fields in order.
    Struct {
        /// Name of the Rust struct.
        name: &'static str,
        /// Fields in serialization order.
        fields: Vec<Field>,
    },
    /// A variable-length sequence, with its element's shape if the value had
    /// an element.
    Sequence(Option<Box<Shape>>),
    /// A fixed-length array (a Rust `[T; N]`), with its element's shape if
    /// `N > 0`.
    Array(usize, Option<Box<Shape>>),
}

/// One field of a struct.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Field name.
    pub name: &'static str,
    /// Its layout.
    pub shape: Shape,
}

/// Why a value has no ROS layout (a type CDR messages do not use).
#[derive(Debug)]
pub struct SchemaError(String);

impl std::fmt::Display for SchemaError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SchemaError {}

impl ser::Error for SchemaError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        SchemaError(msg.to_string())
    }
}

/// The layout of `value`.
pub fn shape_of<T: Serialize + ?Sized>(value: &T) -> Result<Shape, SchemaError> {
    value.serialize(ShapeSerializer)
}

/// The fields of the message struct `T`, read from `T::default()`.
pub fn fields_of<T: Serialize + Default>() -> Result<Vec<Field>, SchemaError> {
    match shape_of(&T::default())? {
        Shape::Struct { fields, .. } => Ok(fields),
        other => Err(SchemaError(format!("not a struct: {other:?}"))),
    }
}

struct ShapeSerializer;

fn unsupported(what: &str) -> SchemaError {
    SchemaError(format!("{what} has no ROS message layout"))
}

impl ser::Serializer for ShapeSerializer {
    type Ok = Shape;
    type Error = SchemaError;
    type SerializeSeq = SeqShape;
    type SerializeTuple = SeqShape;
    type SerializeTupleStruct = SeqShape;
    type SerializeTupleVariant = ser::Impossible<Shape, SchemaError>;
    type SerializeMap = ser::Impossible<Shape, SchemaError>;
    type SerializeStruct = StructShape;
    type SerializeStructVariant = ser::Impossible<Shape, SchemaError>;

    fn serialize_bool(self, _: bool) -> Result<Shape, SchemaError> {
        Ok(Shape::Bool)
    }
    fn serialize_i8(self, _: i8) -> Result<Shape, SchemaError> {
        Ok(Shape::I8)
    }
    fn serialize_i16(self, _: i16) -> Result<Shape, SchemaError> {
        Ok(Shape::I16)
    }
    fn serialize_i32(self, _: i32) -> Result<Shape, SchemaError> {
        Ok(Shape::I32)
    }
    fn serialize_i64(self, _: i64) -> Result<Shape, SchemaError> {
        Ok(Shape::I64)
    }
    fn serialize_u8(self, _: u8) -> Result<Shape, SchemaError> {
        Ok(Shape::U8)
    }
    fn serialize_u16(self, _: u16) -> Result<Shape, SchemaError> {
        Ok(Shape::U16)
    }
    fn serialize_u32(self, _: u32) -> Result<Shape, SchemaError> {
        Ok(Shape::U32)
    }
    fn serialize_u64(self, _: u64) -> Result<Shape, SchemaError> {
        Ok(Shape::U64)
    }
    fn serialize_f32(self, _: f32) -> Result<Shape, SchemaError> {
        Ok(Shape::F32)
    }
    fn serialize_f64(self, _: f64) -> Result<Shape, SchemaError> {
        Ok(Shape::F64)
    }
    fn serialize_char(self, _: char) -> Result<Shape, SchemaError> {
        Err(unsupported("a Rust char"))
    }
    fn serialize_str(self, _: &str) -> Result<Shape, SchemaError> {
        Ok(Shape::String)
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Shape, SchemaError> {
        Ok(Shape::Sequence(Some(Box::new(Shape::U8))))
    }
    fn serialize_none(self) -> Result<Shape, SchemaError> {
        Err(unsupported("an Option"))
    }
    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<Shape, SchemaError> {
        Err(unsupported("an Option"))
    }
    fn serialize_unit(self) -> Result<Shape, SchemaError> {
        Err(unsupported("()"))
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<Shape, SchemaError> {
        Err(unsupported(name))
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Shape, SchemaError> {
        Err(unsupported(name))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<Shape, SchemaError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Shape, SchemaError> {
        Err(unsupported(name))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<SeqShape, SchemaError> {
        Ok(SeqShape::new(None))
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqShape, SchemaError> {
        Ok(SeqShape::new(Some(len)))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<SeqShape, SchemaError> {
        Ok(SeqShape::new(Some(len)))
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, SchemaError> {
        Err(unsupported(name))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, SchemaError> {
        Err(unsupported("a map"))
    }
    fn serialize_struct(self, name: &'static str, len: usize) -> Result<StructShape, SchemaError> {
        Ok(StructShape {
            name,
            fields: Vec::with_capacity(len),
        })
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, SchemaError> {
        Err(unsupported(name))
    }
}

struct SeqShape {
    fixed: Option<usize>,
    count: usize,
    element: Option<Shape>,
}

impl SeqShape {
    /// An empty collector: `fixed` is the length of a fixed-size array
    /// (`None` for a variable-length sequence).
    fn new(fixed: Option<usize>) -> Self {
        SeqShape {
            fixed,
            count: 0,
            element: None,
        }
    }

    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SchemaError> {
        let shape = shape_of(value)?;
        match &self.element {
            Some(first) if *first != shape => {
                return Err(SchemaError(format!(
                    "elements of differing layout: {first:?} and {shape:?}"
                )))
            }
            Some(_) => {}
            None => self.element = Some(shape),
        }
        self.count += 1;
        Ok(())
    }

    fn finish(self) -> Shape {
        let element = self.element.map(Box::new);
        match self.fixed {
            Some(len) => Shape::Array(len, element),
            None => Shape::Sequence(element),
        }
    }
}

/// Implements serde's sequence-like serializer traits for [`SeqShape`]:
/// sequences, tuples (fixed arrays) and tuple structs all collect their
/// elements with [`SeqShape::element`]; only the trait and the name of its
/// element method differ.
macro_rules! seq_shape_serializer {
    ($($serde_trait:ident :: $element_method:ident),* $(,)?) => {
        $(
            impl ser::$serde_trait for SeqShape {
                type Ok = Shape;
                type Error = SchemaError;
                fn $element_method<T: Serialize + ?Sized>(
                    &mut self,
                    value: &T,
                ) -> Result<(), SchemaError> {
                    self.element(value)
                }
                fn end(self) -> Result<Shape, SchemaError> {
                    Ok(self.finish())
                }
            }
        )*
    };
}

seq_shape_serializer!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
);

struct StructShape {
    name: &'static str,
    fields: Vec<Field>,
}

impl ser::SerializeStruct for StructShape {
    type Ok = Shape;
    type Error = SchemaError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), SchemaError> {
        self.fields.push(Field {
            name: key,
            shape: shape_of(value)?,
        });
        Ok(())
    }
    fn end(self) -> Result<Shape, SchemaError> {
        Ok(Shape::Struct {
            name: self.name,
            fields: self.fields,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize, Default)]
    struct Inner {
        a: u8,
    }

    #[derive(serde::Serialize, Default)]
    struct Outer {
        x: f64,
        inner: Inner,
        names: Vec<String>,
        fixed: [f32; 3],
        full: Vec<i32>,
    }

    #[test]
    fn reads_fields_in_order_with_nested_layouts() {
        let value = Outer {
            full: vec![1, 2],
            ..Outer::default()
        };
        let Shape::Struct { name, fields } = shape_of(&value).unwrap() else {
            panic!()
        };
        assert_eq!(name, "Outer");
        let names: Vec<_> = fields.iter().map(|f| f.name).collect();
        assert_eq!(names, ["x", "inner", "names", "fixed", "full"]);
        assert_eq!(fields[0].shape, Shape::F64);
        assert_eq!(
            fields[1].shape,
            Shape::Struct {
                name: "Inner",
                fields: vec![Field {
                    name: "a",
                    shape: Shape::U8
                }]
            }
        );
        assert_eq!(fields[2].shape, Shape::Sequence(None));
        assert_eq!(fields[3].shape, Shape::Array(3, Some(Box::new(Shape::F32))));
        assert_eq!(fields[4].shape, Shape::Sequence(Some(Box::new(Shape::I32))));
    }

    #[test]
    fn refuses_types_without_a_ros_layout() {
        assert!(shape_of(&Some(1u8)).is_err());
        assert!(shape_of(&'c').is_err());
    }
}
