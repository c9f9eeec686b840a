//! The payload codec on Zenoh: which format (protobuf or proto3 JSON) a sample or query carries,
//! the Zenoh encoding to answer with, and decoding a payload in the format it came in.

use crate::limits::{Limits, Payload};
use crate::wire::malformed;
use dmplab_proto::codec::{self, DecodeError, Format};
use dmplab_proto::v1;
use zenoh::bytes::{Encoding, ZBytes};

/// The format of a payload with `encoding`.
pub fn format_of(encoding: &Encoding, payload: &[u8]) -> Format {
    Format::detect(&encoding.to_string(), payload)
}

/// The Zenoh encoding of a format.
pub fn encoding(format: Format) -> Encoding {
    match format {
        Format::Protobuf => Encoding::APPLICATION_PROTOBUF,
        Format::Json => Encoding::APPLICATION_JSON,
    }
}

/// Decodes a payload in the format its encoding names (or that its bytes suggest); also returns
/// that format, to answer in it.
pub fn decode<M>(encoding: &Encoding, payload: Option<&ZBytes>) -> (Format, Result<M, DecodeError>)
where
    M: prost::Message + Default + serde::de::DeserializeOwned,
{
    let bytes = payload.map(|p| p.to_bytes()).unwrap_or_default();
    let format = format_of(encoding, &bytes);
    (format, codec::decode(format, &bytes))
}

/// [`decode`] after checking the payload's length against the limit of `kind`: an oversized
/// payload is refused (INVALID_ARGUMENT naming the limit) before it is copied or decoded; its
/// format, for the reply, comes from its encoding or its first bytes. A payload that does not
/// decode is MALFORMED.
pub fn decode_within<M>(
    encoding: &Encoding,
    payload: Option<&ZBytes>,
    limits: &Limits,
    kind: Payload,
) -> (Format, Result<M, v1::Error>)
where
    M: prost::Message + Default + serde::de::DeserializeOwned,
{
    let len = payload.map_or(0, ZBytes::len);
    if let Err(e) = limits.check_payload(kind, len) {
        let head = payload.and_then(|p| p.slices().next()).unwrap_or_default();
        return (format_of(encoding, head), Err(e));
    }
    let (format, decoded) = decode(encoding, payload);
    (format, decoded.map_err(|e| malformed(&e)))
}

/// Decodes a sample's payload in the format it came in.
pub fn decode_sample<M>(sample: &zenoh::sample::Sample) -> Result<M, DecodeError>
where
    M: prost::Message + Default + serde::de::DeserializeOwned,
{
    decode(sample.encoding(), Some(sample.payload())).1
}

/// The format to answer a query in: its payload's, or for a query without payload the
/// selector parameter `format=json|protobuf` (so `z_get -s 'dmplab/library/tasks?format=json'`
/// works from any client), protobuf by default.
pub fn reply_format(query: &zenoh::query::Query) -> Format {
    match query.payload() {
        Some(p) if !p.is_empty() => {
            let encoding = query.encoding().cloned().unwrap_or_default();
            format_of(&encoding, &p.to_bytes())
        }
        _ => match query.parameters().get("format") {
            Some(f) if f.eq_ignore_ascii_case("json") => Format::Json,
            _ => Format::Protobuf,
        },
    }
}
