//! Real windows for the tests: an Xvfb server of their own, found on the PATH.
#![allow(clippy::unwrap_used, clippy::expect_used, dead_code)]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// An Xvfb server of the test's own, stopped (and its socket and lock removed) when dropped.
pub struct Xvfb {
    child: std::process::Child,
    /// The display number, `:N`.
    pub display: u32,
}

impl Xvfb {
    /// Starts Xvfb with one screen of `screen` (`WxHxD`) on a free display and waits until it
    /// accepts connections.
    ///
    /// `-displayfd` lets the server pick a display no other server (or stale socket of a killed
    /// one) holds, and it writes the number only once it is ready: a fixed display number with a
    /// wait for its socket raced against stale sockets left in `/tmp/.X11-unix`.
    pub fn start(program: &Path, screen: &str) -> Result<Self, String> {
        let mut child = Command::new(program)
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                screen,
                "-nolisten",
                "tcp",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start Xvfb: {e}"))?;
        let stdout = child.stdout.take().ok_or("Xvfb has no stdout")?;
        let (sender, receiver) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let read = std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut line);
            let _ = sender.send(read.map(|_| line));
        });
        let mut server = Self { child, display: 0 };
        let line = match receiver.recv_timeout(Duration::from_secs(30)) {
            Ok(Ok(line)) => line,
            Ok(Err(e)) => return Err(format!("reading Xvfb's display number: {e}")),
            Err(_) => return Err("Xvfb gave no display number within 30 s".into()),
        };
        server.display = line
            .trim()
            .parse()
            .map_err(|_| format!("Xvfb exited or printed no display number: {line:?}"))?;
        Ok(server)
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        // SIGTERM first so that Xvfb removes its socket and lock file; SIGKILL leaves both behind.
        let terminated = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .is_ok_and(|s| s.success());
        if terminated {
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(5) {
                if matches!(self.child.try_wait(), Ok(Some(_))) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The program `name` on the PATH.
pub fn which(name: &str) -> Result<std::path::PathBuf, ()> {
    let path = std::env::var_os("PATH").ok_or(())?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .ok_or(())
}

/// A private (0700) XDG runtime directory under `dir`, as winit wants.
pub fn private_runtime_dir(dir: &Path) -> std::path::PathBuf {
    let runtime = dir.join("xdg-runtime");
    std::fs::create_dir_all(&runtime).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&runtime, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    runtime
}
