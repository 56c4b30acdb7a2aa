//! The worker processes: started each in its own process group (a terminal's Ctrl-C reaches
//! only the coordinator, which then stops them in order), killed by the kernel when the thread
//! that started them dies (the worker asks for it: `PR_SET_PDEATHSIG`), reaped on every tick (an unreaped
//! zombie keeps its pid and its iceoryx2 node "alive"), killed by pid when asked, and all
//! killed and reaped when this is dropped, so that none is ever left running.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};

use anyhow::Context;

/// The worker processes of one dispatch.
pub struct Workers {
    exe: PathBuf,
    args: Vec<OsString>,
    children: BTreeMap<u32, Child>,
}

impl Workers {
    /// Workers started as `exe --run RUN --config CONFIG --coordinator-pid PID
    /// [--case-time-limit-s S] <extra> --worker N`.
    pub fn new(
        exe: PathBuf,
        run: &str,
        config: &std::path::Path,
        case_limit: Option<std::time::Duration>,
        extra: &[OsString],
    ) -> Self {
        let mut args: Vec<OsString> = vec![
            "--run".into(),
            run.into(),
            "--config".into(),
            config.as_os_str().to_owned(),
            "--coordinator-pid".into(),
            std::process::id().to_string().into(),
        ];
        if let Some(limit) = case_limit {
            args.extend(["--case-time-limit-s".into(), limit.as_secs_f64().to_string().into()]);
        }
        args.extend(extra.iter().cloned());
        Self { exe, args, children: BTreeMap::new() }
    }

    /// Starts worker `id`.
    pub fn spawn(&mut self, id: u32) -> anyhow::Result<u32> {
        let child = Command::new(&self.exe)
            .args(&self.args)
            .arg("--worker")
            .arg(id.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .process_group(0)
            .spawn()
            .with_context(|| format!("starting the worker {}", self.exe.display()))?;
        let pid = child.id();
        self.children.insert(id, child);
        Ok(pid)
    }

    /// The pid of worker `id`, while it has not been reaped.
    pub fn pid(&self, id: u32) -> Option<u32> {
        self.children.get(&id).map(Child::id)
    }

    /// Workers not yet reaped.
    pub fn len(&self) -> usize {
        self.children.len()
    }

    /// Reaps the workers that exited.
    pub fn reap(&mut self) -> Vec<(u32, ExitStatus)> {
        let mut gone = Vec::new();
        for (&id, child) in self.children.iter_mut() {
            match child.try_wait() {
                Ok(Some(status)) => gone.push((id, status)),
                Ok(None) => {}
                Err(e) => tracing::warn!(worker = id, error = %e, "cannot query the worker's status"),
            }
        }
        for (id, _) in &gone {
            self.children.remove(id);
        }
        gone
    }

    /// Sends SIGKILL to worker `id` (it is reaped by a later `reap`).
    pub fn kill(&mut self, id: u32) {
        if let Some(child) = self.children.get_mut(&id) {
            if let Err(e) = child.kill() {
                tracing::warn!(worker = id, error = %e, "cannot kill the worker");
            }
        }
    }

    /// Kills every worker still running and waits for all.
    pub fn kill_all(&mut self) {
        for (id, child) in self.children.iter_mut() {
            let _ = child.kill();
            if let Err(e) = child.wait() {
                tracing::warn!(worker = *id, error = %e, "cannot reap the worker");
            }
        }
        self.children.clear();
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.kill_all();
    }
}
