//! stand.toml's `[canopen]` section: the nodes the recorder starts and watches.
//!
//! ```toml
//! [canopen]
//! sdo_timeout_ms = 200           # optional, default 200
//!
//! [[canopen.nodes]]
//! id = 5                         # node id, 1..=127
//! name = "boom transmitter"      # optional
//! heartbeat_timeout_ms = 300     # optional, default 3 x the node's 0x1017
//! heartbeat_ms = 100             # optional: what `record --canopen-configure` writes
//!                                # into 0x1017 (default 100)
//! eds = "pt-boom.eds"            # optional, relative to stand.toml
//! ```
//!
//! A role fed by a transmitter names its node and object instead of a DBC message and
//! signal (`node = 5`, `object = 0x9130`, `subindex = 1`); see [`crate::stand`].

use serde::Deserialize;

use crate::{Error, Result};

/// Default SDO time-out \[ms\].
pub const SDO_TIMEOUT_MS: u64 = 200;
/// The heartbeat time-out is this many producer periods (object 0x1017) by default.
pub const HEARTBEAT_PERIODS: u64 = 3;
/// The producer heartbeat time `--canopen-configure` writes by default \[ms\].
pub const HEARTBEAT_MS: u16 = 100;

/// One configured node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    /// Node id (1..=127).
    pub id: u8,
    /// What stand.toml calls it.
    pub name: String,
    /// Heartbeat time-out \[ms\], when stand.toml sets one.
    pub heartbeat_timeout_ms: Option<u64>,
    /// The EDS file, as written in stand.toml (relative to its folder).
    pub eds: Option<String>,
    /// The producer heartbeat time \[ms\] `--canopen-configure` writes (0x1017).
    pub heartbeat_ms: u16,
}

/// The `[canopen]` section.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Canopen {
    /// SDO time-out \[ms\].
    pub sdo_timeout_ms: u64,
    /// The nodes, in stand.toml order.
    pub nodes: Vec<Node>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCanopen {
    sdo_timeout_ms: Option<u64>,
    #[serde(default)]
    nodes: Vec<RawNode>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNode {
    id: u32,
    name: Option<String>,
    heartbeat_timeout_ms: Option<u64>,
    heartbeat_ms: Option<u16>,
    eds: Option<String>,
}

impl RawCanopen {
    pub(crate) fn validate(self) -> Result<Canopen> {
        let sdo_timeout_ms = self.sdo_timeout_ms.unwrap_or(SDO_TIMEOUT_MS);
        if !(1..=60_000).contains(&sdo_timeout_ms) {
            return Err(Error::Stand(format!(
                "[canopen] sdo_timeout_ms = {sdo_timeout_ms}: expected 1 ..= 60000"
            )));
        }
        if self.nodes.is_empty() {
            return Err(Error::Stand(
                "[canopen] has no [[canopen.nodes]]: list the node ids the recorder starts".into(),
            ));
        }
        let mut nodes: Vec<Node> = Vec::new();
        for n in self.nodes {
            if !super::valid_node(n.id) {
                return Err(Error::Stand(format!(
                    "[[canopen.nodes]] id = {}: a CANopen node id is 1 ..= 127",
                    n.id
                )));
            }
            let id = n.id as u8;
            if nodes.iter().any(|m| m.id == id) {
                return Err(Error::Stand(format!(
                    "[[canopen.nodes]] id = {id} is listed twice"
                )));
            }
            if let Some(t) = n.heartbeat_timeout_ms
                && !(1..=600_000).contains(&t)
            {
                return Err(Error::Stand(format!(
                    "[[canopen.nodes]] id = {id}: heartbeat_timeout_ms = {t}: expected 1 ..= 600000"
                )));
            }
            let heartbeat_ms = n.heartbeat_ms.unwrap_or(HEARTBEAT_MS);
            if heartbeat_ms == 0 {
                return Err(Error::Stand(format!(
                    "[[canopen.nodes]] id = {id}: heartbeat_ms = 0 would switch the heartbeat off: expected 1 ..= 65535"
                )));
            }
            nodes.push(Node {
                heartbeat_ms,
                id,
                name: n.name.unwrap_or_else(|| format!("node {id}")),
                heartbeat_timeout_ms: n.heartbeat_timeout_ms,
                eds: n.eds,
            });
        }
        Ok(Canopen {
            sdo_timeout_ms,
            nodes,
        })
    }
}

impl Canopen {
    /// The configured node `id`.
    pub fn node(&self, id: u8) -> Option<&Node> {
        self.nodes.iter().find(|n| n.id == id)
    }
}
