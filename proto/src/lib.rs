//! The dmplab wire contract, generated from `proto/dmplab/v1/dmplab.proto`.
//!
//! Architecture invariant: this crate is the only definition of the wire. It holds the generated
//! types, the codec that maps a payload encoding (protobuf or proto3 JSON) to bytes, and the key
//! space; nothing else, but for the mutations of valid payloads that the fuzz tests feed the
//! services (`mutate`, feature `fuzz`).

pub mod codec;
pub mod keys;
#[cfg(any(test, feature = "fuzz"))]
pub mod mutate;

/// Generated types of package `dmplab.v1`. Their doc comments are the `.proto` file's comments,
/// written for protobuf readers (`<task>` is a key placeholder there, `[3]` an index), so rustdoc's
/// HTML and link checks do not apply to them.
#[allow(
    clippy::all,
    clippy::pedantic,
    missing_docs,
    rustdoc::invalid_html_tags,
    rustdoc::broken_intra_doc_links
)]
pub mod v1 {
    include!(concat!(env!("OUT_DIR"), "/dmplab.v1.rs"));
    include!(concat!(env!("OUT_DIR"), "/dmplab.v1.serde.rs"));
}

/// The encoded file descriptor set of the contract (for reflection-based tools).
pub const FILE_DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/dmplab_descriptor.bin"));
