//! The parsed form of LCM type files: packages, structs, members, dimensions, constants.

/// An LCM primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// `int8_t`
    Int8,
    /// `int16_t`
    Int16,
    /// `int32_t`
    Int32,
    /// `int64_t`
    Int64,
    /// `byte` (unsigned 8 bit)
    Byte,
    /// `float` (IEEE 754 binary32)
    Float,
    /// `double` (IEEE 754 binary64)
    Double,
    /// `string` (int32 length including the NUL, bytes, NUL)
    String,
    /// `boolean` (one byte)
    Boolean,
}

impl Primitive {
    /// The primitive named `name` in LCM's type language, if any.
    pub fn from_lcm_name(name: &str) -> Option<Self> {
        Some(match name {
            "int8_t" => Self::Int8,
            "int16_t" => Self::Int16,
            "int32_t" => Self::Int32,
            "int64_t" => Self::Int64,
            "byte" => Self::Byte,
            "float" => Self::Float,
            "double" => Self::Double,
            "string" => Self::String,
            "boolean" => Self::Boolean,
            _ => return None,
        })
    }

    /// The name as written in `.lcm` files (and hashed by lcm-gen).
    pub fn lcm_name(self) -> &'static str {
        match self {
            Self::Int8 => "int8_t",
            Self::Int16 => "int16_t",
            Self::Int32 => "int32_t",
            Self::Int64 => "int64_t",
            Self::Byte => "byte",
            Self::Float => "float",
            Self::Double => "double",
            Self::String => "string",
            Self::Boolean => "boolean",
        }
    }

    /// True for the types an array dimension may name (lcm-gen: "must be an integer type").
    pub fn is_integer(self) -> bool {
        matches!(self, Self::Int8 | Self::Int16 | Self::Int32 | Self::Int64)
    }

    /// Smallest number of bytes one value takes on the wire.
    pub fn min_encoded_size(self) -> usize {
        match self {
            Self::Int8 | Self::Byte | Self::Boolean => 1,
            Self::Int16 => 2,
            Self::Int32 | Self::Float => 4,
            Self::Int64 | Self::Double => 8,
            Self::String => 5,
        }
    }
}

/// A fully qualified struct name: package path plus the struct's own name.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TypeName {
    /// Package components (`lcmtest.inner` -> `["lcmtest", "inner"]`); empty without a package.
    pub package: Vec<String>,
    /// The struct's name, e.g. `planar_lidar_t`.
    pub name: String,
}

impl TypeName {
    /// The dotted name, e.g. `bot_core.planar_lidar_t`.
    pub fn dotted(&self) -> String {
        if self.package.is_empty() {
            self.name.clone()
        } else {
            format!("{}.{}", self.package.join("."), self.name)
        }
    }
}

impl std::fmt::Display for TypeName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.dotted())
    }
}

/// The type of a member: a primitive or a (resolved) struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MemberType {
    /// One of LCM's primitives.
    Primitive(Primitive),
    /// A struct, fully qualified after resolution.
    Struct(TypeName),
}

/// The size of one array dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dimension {
    /// A constant size (> 0), with the literal as written (lcm-gen hashes the text).
    Const {
        /// The size.
        size: usize,
        /// The literal as written in the source.
        text: String,
    },
    /// A size held by an earlier integer member of the same struct.
    Var(String),
}

/// One member (field) of a struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Member {
    /// Field name as written.
    pub name: String,
    /// Element type.
    pub ty: MemberType,
    /// Array dimensions, outermost first; empty for a scalar.
    pub dims: Vec<Dimension>,
    /// Comment text attached to the member (may be empty).
    pub doc: String,
}

/// A constant's value, already checked against its type.
#[derive(Debug, Clone, PartialEq)]
pub enum ConstValue {
    /// An integer constant.
    Int(i64),
    /// A floating-point constant.
    Float(f64),
}

/// One `const` declaration.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    /// Constant name.
    pub name: String,
    /// Its type (integer or floating point only).
    pub ty: Primitive,
    /// Its value.
    pub value: ConstValue,
    /// The literal as written.
    pub text: String,
    /// Comment text attached to the constant (may be empty).
    pub doc: String,
}

/// One struct definition.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct {
    /// Fully qualified name.
    pub name: TypeName,
    /// Members in declaration order (the order on the wire and in the hash).
    pub members: Vec<Member>,
    /// Constants in declaration order.
    pub constants: Vec<Constant>,
    /// Comment text before the struct (may be empty).
    pub doc: String,
    /// The file it came from (for messages).
    pub source: String,
}
