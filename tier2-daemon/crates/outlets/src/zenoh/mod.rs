//! The suit through Zenoh — its key expressions and envelope ([`keys`]), the publisher peer
//! of the fan-out ([`publish`]), the configuration a late joiner queries ([`describe`]).
//! The Zenoh crate itself is behind the `zenoh` feature (it is most of a fresh build); the
//! keys and the envelope are always here, so a studio's recording can be read without it.

#[cfg(feature = "zenoh")]
pub mod describe;
pub mod keys;
#[cfg(feature = "zenoh")]
pub mod publish;
