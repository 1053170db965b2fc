//! What `/proc` says of a process: the iceoryx2 segments it has mapped
//! from /dev/shm, their size, and its resident set (the leak and clean-up
//! tests' probes).

/// The files in /dev/shm a process has mapped (iceoryx2's segments).
pub fn shm_files(pid: u32) -> std::collections::BTreeSet<String> {
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).unwrap_or_default();
    maps.lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .filter(|p| p.starts_with("/dev/shm/"))
        .map(String::from)
        .collect()
}

/// Whether the daemon `daemon` has taken client `client`'s connection in
/// completely, which it does once it has served the client: the client has
/// its own segments (not among `before`, what the daemon mapped before the
/// client came: a request segment `*.data` and two `*.connection`s), and the
/// daemon maps every segment the client maps. Except the client's wake-up
/// listener (`*.event_mgmt`): the daemon maps that only once it has woken
/// the client, which it does only when the client blocks (the state page).
pub fn daemon_maps_all_of(daemon: u32, client: u32, before: &std::collections::BTreeSet<String>) -> bool {
    let theirs = shm_files(client);
    let own: Vec<&String> = theirs.difference(before).collect();
    let data = own.iter().filter(|f| f.ends_with(".data")).count();
    let connections = own.iter().filter(|f| f.ends_with(".connection")).count();
    let daemons = shm_files(daemon);
    data >= 1 && connections >= 2 && own.iter().all(|f| f.ends_with(".event_mgmt") || daemons.contains(*f))
}

/// The shared memory a process has mapped from /dev/shm: (segments, bytes).
/// Per process, so that other processes on the machine do not disturb it.
pub fn shm_footprint(pid: u32) -> (usize, u64) {
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).unwrap_or_default();
    let mut files = std::collections::BTreeSet::new();
    let mut bytes = 0u64;
    for line in maps.lines().filter(|l| l.contains("/dev/shm/")) {
        let range = line.split_whitespace().next().unwrap_or("0-0");
        let (a, b) = range.split_once('-').unwrap_or(("0", "0"));
        let (a, b) = (u64::from_str_radix(a, 16).unwrap_or(0), u64::from_str_radix(b, 16).unwrap_or(0));
        bytes += b.saturating_sub(a);
        files.insert(line.split_whitespace().last().unwrap_or("").to_string());
    }
    (files.len(), bytes)
}

/// A process's resident set size (kB).
pub fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}
