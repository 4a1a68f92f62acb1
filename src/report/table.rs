//! Typed CSV tables: one `Serialize` struct per row, whose field names (after serde's renames)
//! are the column names, so a header cannot drift from its rows.
//!
//! The cells print exactly as [`Cell`] does (floats shortest round-trip with `{:?}`, `NaN`,
//! `inf`, `-inf`; `None` empty), which `csv::Writer::serialize` does not (it writes `1e-5` as
//! `0.00001`). Hence a small serializer that turns a row into cells, written with
//! `csv::Writer::write_record`.
//!
//! The header comes from the row *type*, not from a row, so an empty table still has one: a row
//! type also derives `Deserialize`, and [`header`] asks its derived implementation for the field
//! names it expects. Every row's own field names are checked against that header too, so a
//! `skip_serializing_if` or a serialize-only rename is an error instead of a shifted column.
//!
//! A cell may be a number, a bool, a string or char, an `Option` of one, a unit enum variant
//! (its serde name) or a newtype around one; anything else (a nested struct, a sequence, a map)
//! is an error naming the column.

use serde::de::{self, Deserialize, Deserializer, Visitor};
use serde::ser::{self, Impossible, Serialize, Serializer};

use super::Cell;

/// What went wrong turning a row type or row into CSV.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct TableError(String);

impl ser::Error for TableError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        TableError(msg.to_string())
    }
}

/// The column names of row type `R`, in field order.
pub fn header<R: Deserialize<'static>>() -> Result<&'static [&'static str], TableError> {
    match R::deserialize(FieldNames) {
        Err(FieldNamesError::Found(fields)) => Ok(fields),
        Err(FieldNamesError::Other(why)) => Err(TableError(format!(
            "a table row must be a struct with named fields: {why}"
        ))),
        Ok(_) => Err(TableError(
            "a table row must be a struct with named fields".into(),
        )),
    }
}

/// The cells of one row, in field order, with their column names.
pub fn cells<R: Serialize>(row: &R) -> Result<Vec<(&'static str, Cell)>, TableError> {
    row.serialize(RowSerializer)
}

/// Renders `rows` as CSV: the header of `R`, then one line per row.
pub fn table_bytes<R: Serialize + Deserialize<'static>>(rows: &[R]) -> anyhow::Result<Vec<u8>> {
    let columns = header::<R>()?;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(columns)?;
    for (i, row) in rows.iter().enumerate() {
        let cells = cells(row).map_err(|e| anyhow::anyhow!("table row {}: {e}", i + 1))?;
        let names = cells.iter().map(|(name, _)| *name);
        anyhow::ensure!(
            names.eq(columns.iter().copied()),
            "table row {} has the columns {:?} but its type has {:?}",
            i + 1,
            cells.iter().map(|(name, _)| *name).collect::<Vec<_>>(),
            columns
        );
        w.write_record(cells.iter().map(|(_, c)| c.to_string()))?;
    }
    Ok(w.into_inner()?)
}

// ---- field names from a type: a deserializer that only answers `deserialize_struct` ----

struct FieldNames;

#[derive(Debug)]
enum FieldNamesError {
    Found(&'static [&'static str]),
    Other(String),
}

impl std::fmt::Display for FieldNamesError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FieldNamesError::Found(fields) => write!(f, "fields {fields:?}"),
            FieldNamesError::Other(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for FieldNamesError {}

impl de::Error for FieldNamesError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        FieldNamesError::Other(msg.to_string())
    }
}

impl<'de> Deserializer<'de> for FieldNames {
    type Error = FieldNamesError;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(FieldNamesError::Other(
            "its type does not deserialize as a struct".into(),
        ))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Self::Error> {
        Err(FieldNamesError::Found(fields))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

// ---- a row: a struct whose fields become cells ----

struct RowSerializer;

fn not_a_struct<T>(what: &str) -> Result<T, TableError> {
    Err(TableError(format!(
        "a table row must be a struct with named fields, got {what}"
    )))
}

/// Implements the `Serializer` methods that reject a value, `$what` naming it.
macro_rules! reject {
    ($err:ident; $($method:ident($($arg:ty),*) -> $ok:ty = $what:literal;)*) => {
        $(
            fn $method(self, $(_: $arg),*) -> Result<$ok, Self::Error> {
                $err($what)
            }
        )*
    };
}

/// A newtype struct is its inner value; a newtype enum variant is rejected, `$what` naming it.
macro_rules! newtypes {
    ($err:ident, $what:literal) => {
        fn serialize_newtype_struct<T: ?Sized + Serialize>(
            self,
            _: &'static str,
            value: &T,
        ) -> Result<Self::Ok, TableError> {
            value.serialize(self)
        }

        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Self::Ok, TableError> {
            $err($what)
        }
    };
}

impl Serializer for RowSerializer {
    type Ok = Vec<(&'static str, Cell)>;
    type Error = TableError;
    type SerializeSeq = Impossible<Self::Ok, TableError>;
    type SerializeTuple = Impossible<Self::Ok, TableError>;
    type SerializeTupleStruct = Impossible<Self::Ok, TableError>;
    type SerializeTupleVariant = Impossible<Self::Ok, TableError>;
    type SerializeMap = Impossible<Self::Ok, TableError>;
    type SerializeStruct = RowFields;
    type SerializeStructVariant = Impossible<Self::Ok, TableError>;

    fn serialize_struct(self, _: &'static str, len: usize) -> Result<RowFields, TableError> {
        Ok(RowFields(Vec::with_capacity(len)))
    }

    newtypes!(not_a_struct, "an enum variant");

    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Self::Ok, TableError> {
        not_a_struct("an Option")
    }

    reject! { not_a_struct;
        serialize_bool(bool) -> Self::Ok = "a bool";
        serialize_i8(i8) -> Self::Ok = "a number";
        serialize_i16(i16) -> Self::Ok = "a number";
        serialize_i32(i32) -> Self::Ok = "a number";
        serialize_i64(i64) -> Self::Ok = "a number";
        serialize_i128(i128) -> Self::Ok = "a number";
        serialize_u8(u8) -> Self::Ok = "a number";
        serialize_u16(u16) -> Self::Ok = "a number";
        serialize_u32(u32) -> Self::Ok = "a number";
        serialize_u64(u64) -> Self::Ok = "a number";
        serialize_u128(u128) -> Self::Ok = "a number";
        serialize_f32(f32) -> Self::Ok = "a number";
        serialize_f64(f64) -> Self::Ok = "a number";
        serialize_char(char) -> Self::Ok = "a char";
        serialize_str(&str) -> Self::Ok = "a string";
        serialize_bytes(&[u8]) -> Self::Ok = "bytes";
        serialize_none() -> Self::Ok = "an Option";
        serialize_unit() -> Self::Ok = "()";
        serialize_unit_struct(&'static str) -> Self::Ok = "a unit struct";
        serialize_unit_variant(&'static str, u32, &'static str) -> Self::Ok = "an enum variant";
        serialize_seq(Option<usize>) -> Self::SerializeSeq = "a sequence";
        serialize_tuple(usize) -> Self::SerializeTuple = "a tuple";
        serialize_tuple_struct(&'static str, usize) -> Self::SerializeTupleStruct = "a tuple struct";
        serialize_tuple_variant(&'static str, u32, &'static str, usize) -> Self::SerializeTupleVariant = "an enum variant";
        serialize_map(Option<usize>) -> Self::SerializeMap = "a map";
        serialize_struct_variant(&'static str, u32, &'static str, usize) -> Self::SerializeStructVariant = "an enum variant";
    }
}

struct RowFields(Vec<(&'static str, Cell)>);

impl ser::SerializeStruct for RowFields {
    type Ok = Vec<(&'static str, Cell)>;
    type Error = TableError;

    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), TableError> {
        let cell = value
            .serialize(CellSerializer)
            .map_err(|e| TableError(format!("column `{key}`: {e}")))?;
        self.0.push((key, cell));
        Ok(())
    }

    fn end(self) -> Result<Self::Ok, TableError> {
        Ok(self.0)
    }
}

// ---- a cell: one scalar ----

struct CellSerializer;

fn not_a_cell<T>(what: &str) -> Result<T, TableError> {
    Err(TableError(format!(
        "a cell must be a number, bool, string, Option or unit enum variant, got {what}"
    )))
}

/// `f32` as its own shortest round-trip text (not widened to `f64`'s digits), spelled like
/// [`Cell`]'s floats.
fn f32_text(v: f32) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

/// Integers print plainly; those beyond `i64` through their own text (the same digits).
macro_rules! integers {
    ($($method:ident($ty:ty))*) => {
        $(
            fn $method(self, v: $ty) -> Result<Cell, TableError> {
                Ok(i64::try_from(v).map_or_else(|_| Cell::S(v.to_string()), Cell::I))
            }
        )*
    };
}

impl Serializer for CellSerializer {
    type Ok = Cell;
    type Error = TableError;
    type SerializeSeq = Impossible<Cell, TableError>;
    type SerializeTuple = Impossible<Cell, TableError>;
    type SerializeTupleStruct = Impossible<Cell, TableError>;
    type SerializeTupleVariant = Impossible<Cell, TableError>;
    type SerializeMap = Impossible<Cell, TableError>;
    type SerializeStruct = Impossible<Cell, TableError>;
    type SerializeStructVariant = Impossible<Cell, TableError>;

    fn serialize_bool(self, v: bool) -> Result<Cell, TableError> {
        Ok(Cell::from(v))
    }
    integers! { serialize_i8(i8) serialize_i16(i16) serialize_i32(i32) serialize_i64(i64)
    serialize_i128(i128) serialize_u8(u8) serialize_u16(u16) serialize_u32(u32)
    serialize_u64(u64) serialize_u128(u128) }
    fn serialize_f32(self, v: f32) -> Result<Cell, TableError> {
        Ok(Cell::S(f32_text(v)))
    }
    fn serialize_f64(self, v: f64) -> Result<Cell, TableError> {
        Ok(Cell::F(v))
    }
    fn serialize_char(self, v: char) -> Result<Cell, TableError> {
        Ok(Cell::S(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Cell, TableError> {
        Ok(Cell::from(v))
    }
    fn serialize_none(self) -> Result<Cell, TableError> {
        Ok(Cell::S(String::new()))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, value: &T) -> Result<Cell, TableError> {
        value.serialize(self)
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<Cell, TableError> {
        Ok(Cell::from(variant))
    }
    newtypes!(not_a_cell, "an enum variant with data");

    reject! { not_a_cell;
        serialize_bytes(&[u8]) -> Cell = "bytes";
        serialize_unit() -> Cell = "()";
        serialize_unit_struct(&'static str) -> Cell = "a unit struct";
        serialize_seq(Option<usize>) -> Self::SerializeSeq = "a sequence";
        serialize_tuple(usize) -> Self::SerializeTuple = "a tuple";
        serialize_tuple_struct(&'static str, usize) -> Self::SerializeTupleStruct = "a tuple struct";
        serialize_tuple_variant(&'static str, u32, &'static str, usize) -> Self::SerializeTupleVariant = "an enum variant with data";
        serialize_map(Option<usize>) -> Self::SerializeMap = "a map";
        serialize_struct(&'static str, usize) -> Self::SerializeStruct = "a nested struct";
        serialize_struct_variant(&'static str, u32, &'static str, usize) -> Self::SerializeStructVariant = "an enum variant with data";
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    const TRICKY: [f64; 12] = [
        1e-5,
        5e-5,
        1e-4,
        0.1 + 0.2,
        -0.0,
        1e300,
        123456789.0,
        1e16,
        f64::MIN_POSITIVE,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];

    #[derive(Serialize, Deserialize)]
    struct Tricky {
        #[serde(rename = "x_m")]
        x: f64,
        n: usize,
        k: i32,
        flag: bool,
        name: String,
    }

    #[test]
    fn cells_print_exactly_like_cell() {
        let rows: Vec<Tricky> = TRICKY
            .iter()
            .enumerate()
            .map(|(i, &x)| Tricky {
                x,
                n: i,
                k: -(i as i32),
                flag: i % 2 == 0,
                name: format!("a,\"b\" {i}"),
            })
            .collect();
        let old: Vec<Vec<Cell>> = rows
            .iter()
            .map(|r| {
                vec![
                    r.x.into(),
                    r.n.into(),
                    r.k.into(),
                    r.flag.into(),
                    r.name.clone().into(),
                ]
            })
            .collect();
        let want = crate::report::csv_bytes(&["x_m", "n", "k", "flag", "name"], &old).unwrap();
        assert_eq!(
            String::from_utf8(table_bytes(&rows).unwrap()).unwrap(),
            String::from_utf8(want).unwrap()
        );
    }

    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    enum Side {
        Forward,
        #[serde(rename = "back")]
        Backward,
    }

    #[derive(Serialize, Deserialize)]
    struct Meters(f64);

    #[derive(Serialize, Deserialize)]
    struct Mixed<'a> {
        side: Side,
        first_failure: Option<f64>,
        label: &'a str,
        c: char,
        small: f32,
        wrapped: Meters,
        #[serde(rename = "p+ (kg m/s)")]
        p_plus: f64,
    }

    #[test]
    fn options_enums_newtypes_and_renames() {
        let rows = [
            Mixed {
                side: Side::Forward,
                first_failure: Some(1e-5),
                label: "sse",
                c: 'x',
                small: 0.1,
                wrapped: Meters(2.5),
                p_plus: 3.0,
            },
            Mixed {
                side: Side::Backward,
                first_failure: None,
                label: "",
                c: 'y',
                small: f32::NEG_INFINITY,
                wrapped: Meters(f64::NAN),
                p_plus: -0.0,
            },
        ];
        let text = String::from_utf8(table_bytes(&rows).unwrap()).unwrap();
        assert_eq!(
            text,
            "side,first_failure,label,c,small,wrapped,p+ (kg m/s)\n\
             forward,1e-5,sse,x,0.1,2.5,3.0\n\
             back,,,y,-inf,NaN,-0.0\n"
        );
    }

    #[test]
    fn an_empty_table_still_has_its_header() {
        let rows: [Mixed; 0] = [];
        assert_eq!(
            String::from_utf8(table_bytes(&rows).unwrap()).unwrap(),
            "side,first_failure,label,c,small,wrapped,p+ (kg m/s)\n"
        );
    }

    #[derive(Serialize, Deserialize)]
    struct Inner {
        a: f64,
    }

    #[derive(Serialize, Deserialize)]
    struct Nested {
        y: f64,
        inner: Inner,
    }

    #[test]
    fn a_nested_struct_is_an_error_naming_its_column() {
        let err = table_bytes(&[Nested {
            y: 1.0,
            inner: Inner { a: 2.0 },
        }])
        .unwrap_err()
        .to_string();
        assert!(err.contains("row 1") && err.contains("`inner`"), "{err}");
        assert!(err.contains("nested struct"), "{err}");
    }

    #[derive(Serialize, Deserialize)]
    struct Vector {
        v: Vec<f64>,
    }

    #[test]
    fn sequences_and_non_struct_rows_are_errors() {
        let err = table_bytes(&[Vector { v: vec![1.0] }])
            .unwrap_err()
            .to_string();
        assert!(err.contains("`v`") && err.contains("sequence"), "{err}");
        let err = table_bytes(&[1.0f64]).unwrap_err().to_string();
        assert!(err.contains("struct with named fields"), "{err}");
    }

    #[derive(Serialize, Deserialize)]
    struct Skips {
        a: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        b: Option<f64>,
    }

    #[test]
    fn a_row_that_skips_a_column_is_an_error() {
        let err = table_bytes(&[Skips { a: 1.0, b: None }])
            .unwrap_err()
            .to_string();
        assert!(err.contains("row 1") && err.contains("columns"), "{err}");
    }
}
