//! The hash-consing table: an open-addressing set of node ids, keyed by the nodes they
//! point to. Each slot is 8 bytes (a 32-bit hash tag and the id) instead of a full copy of
//! the node, so the table of a million-node graph stays small and cache-friendly.

use std::hash::{Hash, Hasher};

use super::build::{Node, NodeHasher, NodeId};

const EMPTY: u64 = u64::MAX;

#[derive(Clone, Debug)]
pub struct NodeTable {
    /// `tag << 32 | id`, or `EMPTY`. The slot index is derived from the tag, so growing
    /// never rehashes nodes.
    slots: Vec<u64>,
    len: usize,
}

impl Default for NodeTable {
    fn default() -> Self {
        NodeTable {
            slots: vec![EMPTY; 64],
            len: 0,
        }
    }
}

fn tag_of(node: &Node) -> u32 {
    let mut hasher = NodeHasher::default();
    node.hash(&mut hasher);
    // A final avalanche (murmur3's fmix64) so that the sequential small integers of node
    // ids spread over the table and linear probing does not cluster.
    let mut h = hasher.finish();
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^= h >> 33;
    (h >> 32) as u32
}

impl NodeTable {
    /// The id of a node equal to `node`, pushing it onto `nodes` first if there is none.
    pub fn find_or_insert(&mut self, nodes: &mut Vec<Node>, node: Node) -> NodeId {
        if (self.len + 1) * 4 > self.slots.len() * 3 {
            self.grow();
        }
        let tag = tag_of(&node);
        let mask = self.slots.len() - 1;
        let mut i = tag as usize & mask;
        loop {
            let slot = self.slots[i];
            if slot == EMPTY {
                let id = u32::try_from(nodes.len())
                    .ok()
                    .filter(|&id| id != u32::MAX)
                    .expect("expression graph exceeds u32::MAX - 1 nodes");
                nodes.push(node);
                self.slots[i] = (u64::from(tag) << 32) | u64::from(id);
                self.len += 1;
                return NodeId(id);
            }
            if (slot >> 32) as u32 == tag {
                let id = slot as u32;
                if nodes[id as usize] == node {
                    return NodeId(id);
                }
            }
            i = (i + 1) & mask;
        }
    }

    fn grow(&mut self) {
        let new_len = self.slots.len() * 2;
        let mask = new_len - 1;
        let mut slots = vec![EMPTY; new_len];
        for &slot in self.slots.iter().filter(|&&s| s != EMPTY) {
            let mut i = (slot >> 32) as usize & mask;
            while slots[i] != EMPTY {
                i = (i + 1) & mask;
            }
            slots[i] = slot;
        }
        self.slots = slots;
    }
}
