//! The iceoryx2 roots of the tests: a fixed set of slots under
//! `<tmp>/sgp-iox2/`, each locked by the scope that holds it, and the
//! clean-up of what dead processes left in a root (iceoryx2's own, and the
//! leftovers it cannot remove).

use std::path::{Path, PathBuf};

/// Where the test roots live: `<tmp>/sgp-iox2/slot-K/`, beside their locks.
fn roots_dir() -> PathBuf {
    std::env::temp_dir().join("sgp-iox2")
}

/// Cleans what dead processes left in iceoryx2 root `root` (their nodes,
/// ports and shared memory, the way iceoryx2 itself does it). Returns how
/// many nodes in it are still alive.
pub fn clean_root(root: &Path) -> usize {
    use iceoryx2::node::{Node, NodeState};
    use iceoryx2::prelude::{ipc, CallbackProgression};
    let config = sgp_ipc::service::config_in(&root.display().to_string());
    let mut alive = 0;
    let _ = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(view) => {
                let _ = view.try_remove_stale_resources();
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => alive += 1,
        }
        CallbackProgression::Continue
    });
    alive
}

/// Cleans a root slot just taken: [`clean_root`], then, where no process of
/// the root is alive, whatever of dead nodes that cleanup cannot remove: a
/// node directory without its details file (a service tag and the monitor
/// files left; seen in CI), which every later listing counts as a dead node
/// and no cleanup removes. iceoryx2 makes the `nodes` directory again.
fn clean_slot(root: &Path) {
    if clean_root(root) == 0 {
        let _ = std::fs::remove_dir_all(root.join("nodes"));
    }
}

/// The nodes (processes) in iceoryx2 root `root`: (alive, dead). A dead
/// node stays until some process of the root cleans up after it.
pub fn node_states(root: &Path) -> (usize, usize) {
    use iceoryx2::node::{Node, NodeState};
    use iceoryx2::prelude::{ipc, CallbackProgression};
    let config = sgp_ipc::service::config_in(&root.display().to_string());
    let (mut alive, mut dead) = (0, 0);
    let _ = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Dead(_) => dead += 1,
            _ => alive += 1,
        }
        CallbackProgression::Continue
    });
    (alive, dead)
}

/// The most roots the tests use at once (scopes alive at the same time on
/// this machine, over every test process).
const MAX_ROOTS: usize = 256;

/// A root slot held by this process: `roots_dir()/slot-K`, locked
/// (`flock`) for as long as the holder lives, so that no other scope takes it
/// at the same time. The slots are reused run after run: iceoryx2 leaves one
/// small management file in /dev/shm per root (its shared-memory prefix), so
/// the number of such files stays bounded by the number of slots ever used
/// at once, instead of growing with every run. What a dead holder left in a
/// slot is cleaned when the slot is taken again.
#[derive(Debug)]
pub(crate) struct Slot {
    /// The root: `roots_dir()/slot-K`.
    pub(crate) root: PathBuf,
    _lock: std::fs::File,
}

impl Slot {
    /// The first free slot, locked and cleaned.
    pub(crate) fn take() -> Self {
        use std::os::fd::AsRawFd;
        let dir = roots_dir();
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
        for k in 0..MAX_ROOTS {
            let path = dir.join(format!("slot-{k}.lock"));
            let lock = std::fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&path)
                .unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
            // SAFETY: flock on a file descriptor this function owns.
            if unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                continue; // another live scope holds it
            }
            let root = dir.join(format!("slot-{k}"));
            std::fs::create_dir_all(&root).unwrap_or_else(|e| panic!("cannot create {}: {e}", root.display()));
            clean_slot(&root);
            return Self { root, _lock: lock };
        }
        panic!("all {MAX_ROOTS} iceoryx2 test roots under {} are in use", dir.display());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node directory without its details file (what CI once left in a
    /// slot): a dead node to every listing, which `clean_root` cannot
    /// remove. A slot taken with no live node in it loses it; one with a
    /// live node keeps everything.
    #[test]
    fn a_slot_loses_the_leftovers_of_dead_nodes_only_when_nothing_in_it_lives() {
        use iceoryx2::prelude::{ipc, NodeBuilder};
        let root = crate::scratch_dir("slot-clean", "root");
        let config = sgp_ipc::service::config_in(&root.display().to_string());
        let prefix = config.global.prefix.to_string();
        // The files CI left: the node's monitor files and a service tag,
        // no details file.
        let id = "418562382724785759342890917593759";
        let nodes = root.join("nodes");
        let leftover = nodes.join(id);
        let plant = || {
            std::fs::create_dir_all(&leftover).unwrap();
            std::fs::write(leftover.join(format!("{prefix}de9a8eb9c094139cc3675357355062edc1a7d25a.service_tag")), b"")
                .unwrap();
            for end in ["node_monitor", "node_monitor_owner_lock"] {
                std::fs::write(nodes.join(format!("{prefix}{id}.{end}")), b"").unwrap();
            }
            let context = [0x9f, 0x82, 0, 0, 0xb7, 0xaf, 0x4a, 0x17, 0x4a, 0x22, 0, 0, 0, 0, 0, 0];
            std::fs::write(nodes.join(format!("{prefix}{id}.node_monitor_context")), context).unwrap();
        };
        plant();
        assert_eq!(node_states(&root), (0, 1), "the planted leftover is a dead node");
        clean_root(&root);
        assert_eq!(node_states(&root), (0, 1), "clean_root cannot remove it");
        clean_slot(&root);
        assert_eq!(node_states(&root), (0, 0));
        // A live node in the root: nothing is removed.
        let node = NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap();
        plant();
        clean_slot(&root);
        assert!(leftover.is_dir(), "removed beside a live node");
        assert_eq!(node_states(&root), (1, 1));
        drop(node);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
