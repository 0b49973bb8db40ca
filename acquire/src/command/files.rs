//! The stand files a command works with, once loaded ([`super::setup::StandArgs::load`]).

use crate::decode::Decoder;
use crate::stand::StandConfig;

/// The DBC and stand texts (files or the built-in ones), parsed.
pub struct StandFiles {
    /// The DBC text (UTF-8; with a CANopen stand's TPDOs merged in).
    pub dbc: String,
    /// The stand.toml text.
    pub stand_text: String,
    /// stand.toml, parsed.
    pub stand: StandConfig,
    /// The decoder of `dbc` for `stand`.
    pub decoder: Decoder,
}
