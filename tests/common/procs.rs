//! Processes from the outside: signals, /proc, and the workers of a run.

use std::path::Path;
use std::process::Command;

/// `kill -SIGNAL PID`.
pub fn signal(pid: u32, sig: &str) {
    let st = Command::new("kill").args([&format!("-{sig}"), &pid.to_string()]).status().expect("run kill");
    assert!(st.success(), "kill -{sig} {pid} failed");
}

/// The fields of /proc/PID/stat after the command name: state, ppid, …
pub fn proc_stat(pid: u32) -> Option<(String, char, u32)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let open = text.find('(')?;
    let close = text.rfind(')')?;
    let comm = text[open + 1..close].to_owned();
    let mut rest = text[close + 1..].split_whitespace();
    let state = rest.next()?.chars().next()?;
    let ppid = rest.next()?.parse().ok()?;
    Some((comm, state, ppid))
}

/// True while `pid` is a process that has not exited (a zombie has exited).
pub fn is_running(pid: u32) -> bool {
    matches!(proc_stat(pid), Some((_, state, _)) if state != 'Z' && state != 'X')
}

/// The `tuftsweep-worker` processes whose `--config` is in `out` (the workers of that run,
/// whoever their parent is now).
pub fn workers_of(out: &Path) -> Vec<u32> {
    let config = out.join("case-config.toml");
    let config = config.as_os_str().as_encoded_bytes();
    let mut pids = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else { continue };
        let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline")) else { continue };
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        let is_worker = args.first().is_some_and(|a| a.ends_with(b"tuftsweep-worker"));
        if is_worker && args.contains(&config) && is_running(pid) {
            pids.push(pid);
        }
    }
    pids
}
