//! `dmplab up --physics mujoco` when the simulator is missing, dies or does not come up, and
//! on Ctrl-C: a typed error naming what to do (the install command, the simulator's log), a
//! non-zero exit, and no simulator left running. A stand-in simulator (a shell script that
//! writes its pid and sleeps) plays the one that does not come up; the real MuJoCo lab is
//! tests/physics/test_up_physics.py's.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A fresh directory for one test.
fn tempdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dmplab-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// `dmplab up --physics mujoco --exit-after-demo` on a fresh data directory under `dir`.
fn up(dir: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dmplab"));
    c.args(["up", "--physics", "mujoco", "--exit-after-demo", "--data"])
        .arg(dir.join("data"))
        .args(["-l", &format!("tcp/127.0.0.1:{}", free_port())])
        .args(extra)
        .env_remove("DMPLAB_SIM_COMMAND")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A simulator that starts and never brings its worlds up: it writes its pid next to the
/// scenes it was given (`run --lockstep --mjcf-dir DIR ...`: DIR is $4) and sleeps.
fn stand_in(dir: &Path) -> PathBuf {
    let path = dir.join("stuck-sim");
    std::fs::write(
        &path,
        "#!/bin/sh\necho $$ > \"$4/stuck.pid\"\nexec sleep 1000\n",
    )
    .unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path
}

/// The stand-in's pid, once it wrote it.
fn stand_in_pid(dir: &Path, within: Duration) -> u32 {
    let file = dir.join("data/physics/stuck.pid");
    let deadline = Instant::now() + within;
    loop {
        if let Some(pid) = std::fs::read_to_string(&file)
            .ok()
            .and_then(|t| t.trim().parse().ok())
        {
            return pid;
        }
        assert!(Instant::now() < deadline, "the stand-in never started");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Whether `pid` is still a live process (not gone, not a zombie).
fn running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        s.rsplit(')')
            .next()
            .is_some_and(|r| !r.trim_start().starts_with('Z'))
    })
}

fn wait_exit(mut child: Child, within: Duration) -> Output {
    let deadline = Instant::now() + within;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() >= deadline {
            let _ = child.kill();
            panic!("dmplab up did not exit within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// No simulator (a path that is not there, or none on PATH): the typed error with the one
/// install command, before anything started (no data directory was created).
#[test]
fn a_missing_simulator_fails_before_anything_starts_with_the_install_command() {
    let dir = tempdir("up-physics-missing");
    let out = up(&dir, &["--sim-command", "/nonexistent/dmplab-sim"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("the MuJoCo simulator is not installed")
            && e.contains("`pip install ./sim`")
            && e.contains("/nonexistent/dmplab-sim"),
        "{e}"
    );
    let out = up(&dir, &[]).env("PATH", &dir).output().unwrap();
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("`dmplab-sim` is not on PATH") && e.contains("`pip install ./sim`"),
        "{e}"
    );
    assert!(!dir.join("data").exists(), "nothing started");
}

/// A simulator that exits at once: the error says so and names its log.
#[test]
fn a_simulator_that_exits_is_reported_with_its_log() {
    let dir = tempdir("up-physics-exits");
    let out = up(&dir, &["--sim-command", "false"]).output().unwrap();
    assert!(!out.status.success());
    let e = stderr(&out);
    let log = dir.join("data/physics/sim.log");
    assert!(
        e.contains("the simulator `false` exited (exit status: 1) before its worlds came up")
            && e.contains(&log.display().to_string()),
        "{e}"
    );
}

/// A simulator that never comes up: after --sim-timeout the error names its log, and the
/// simulator is killed.
#[test]
fn a_simulator_that_does_not_come_up_is_killed_after_the_timeout() {
    let dir = tempdir("up-physics-stuck");
    let sim = stand_in(&dir);
    let child = up(
        &dir,
        &["--sim-command", sim.to_str().unwrap(), "--sim-timeout", "2"],
    )
    .spawn()
    .unwrap();
    let pid = stand_in_pid(&dir, Duration::from_secs(60));
    let out = wait_exit(child, Duration::from_secs(120));
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("did not bring its worlds up within 2 s") && e.contains("sim.log"),
        "{e}"
    );
    assert!(!running(pid), "the simulator {pid} outlived dmplab up");
}

/// Ctrl-C (SIGINT) while the simulator starts: dmplab up exits and kills it.
#[test]
fn ctrl_c_kills_the_simulator() {
    let dir = tempdir("up-physics-ctrl-c");
    let sim = stand_in(&dir);
    let child = up(
        &dir,
        &[
            "--sim-command",
            sim.to_str().unwrap(),
            "--sim-timeout",
            "600",
        ],
    )
    .spawn()
    .unwrap();
    let pid = stand_in_pid(&dir, Duration::from_secs(60));
    assert!(running(pid));
    // dmplab up waits for the simulator with its signal handlers installed by now.
    std::thread::sleep(Duration::from_millis(500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = wait_exit(child, Duration::from_secs(60));
    assert!(!out.status.success(), "interrupted: {}", stderr(&out));
    assert!(stderr(&out).contains("interrupted"), "{}", stderr(&out));
    assert!(!running(pid), "the simulator {pid} outlived dmplab up");
}
