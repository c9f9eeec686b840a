//! Wire errors: the typed `v1::Error` every service answers bad input with.

use dmplab_proto::codec::DecodeError;
use dmplab_proto::v1;

/// A wire error.
pub fn error(
    code: v1::ErrorCode,
    message: impl Into<String>,
    field: impl Into<String>,
) -> v1::Error {
    v1::Error {
        code: code as i32,
        message: message.into(),
        field: field.into(),
        nearest_distance: 0.0,
        ..Default::default()
    }
}

/// The wire error for a payload that did not decode.
pub fn malformed(e: &DecodeError) -> v1::Error {
    error(v1::ErrorCode::Malformed, e.to_string(), "")
}
