//! The viewer window of `m4d teleop`: MuJoCo's viewer (mujoco-rs) showing the session's
//! physics, its keys read through the viewer's egui callbacks, a hand-held device polled beside
//! them, one env step per env period of wall time, and the heads-up line drawn over the scene.

use std::collections::BTreeSet;
use std::ffi::{c_int, c_ulong, c_void};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow, bail};
use m4d_agents::teleop::gamepad::Gamepad;
use m4d_agents::teleop::spacemouse::SpaceMouse;
use m4d_agents::teleop::{HandInput, KEY_BINDINGS, KeyboardMapper, TeleopScale, TeleopSession};
use mujoco_rs::viewer::{MjViewer, egui};

/// A hand-held device polled beside the keyboard.
pub enum HandDevice {
    /// A 3Dconnexion SpaceMouse.
    SpaceMouse(SpaceMouse),
    /// A gamepad.
    Gamepad(Gamepad),
}

impl HandDevice {
    fn poll(&mut self) -> Result<HandInput> {
        Ok(match self {
            HandDevice::SpaceMouse(device) => device.poll()?,
            HandDevice::Gamepad(device) => device.poll()?,
        })
    }

    fn name(&self) -> &str {
        match self {
            HandDevice::SpaceMouse(device) => device.name(),
            HandDevice::Gamepad(device) => device.name(),
        }
    }
}

/// The keys the viewer's callback saw: held now, and pressed since the last env step.
#[derive(Default)]
struct Keys {
    held: BTreeSet<&'static str>,
    pressed: Vec<&'static str>,
}

/// Longest wait between two frames of the window (s): about 60 frames a second.
const FRAME: Duration = Duration::from_millis(16);

/// The two GLX entry points that release the thread's current context.
struct Glx {
    _library: libloading::Library,
    current_display: unsafe extern "C" fn() -> *mut c_void,
    make_current: unsafe extern "C" fn(*mut c_void, c_ulong, *mut c_void) -> c_int,
}

/// Leaves the thread without the viewer's GLX context current, so that the env's EGL renderer
/// can make its own current for the recorded cameras (libglvnd refuses an EGL context while a
/// GLX one is current); the viewer makes its context current again at the start of each
/// `render`. Nothing happens when the viewer drew with EGL or no GLX library is loaded. Written
/// by hand: it is two calls into the libGL the viewer (glutin) already loaded.
fn release_glx_context() {
    static GLX: OnceLock<Option<Glx>> = OnceLock::new();
    let glx = GLX.get_or_init(|| {
        // SAFETY: libGL.so.1 is the system's OpenGL library (already loaded by glutin for GLX);
        // the symbols are looked up with their C signatures from the GLX 1.3 specification.
        unsafe {
            let library = libloading::Library::new("libGL.so.1").ok()?;
            let current_display = *library.get(b"glXGetCurrentDisplay\0").ok()?;
            let make_current = *library.get(b"glXMakeCurrent\0").ok()?;
            Some(Glx { _library: library, current_display, make_current })
        }
    });
    if let Some(glx) = glx {
        // SAFETY: glXGetCurrentDisplay takes no argument; glXMakeCurrent(display, None, NULL)
        // only releases the calling thread's context, on the display it is current on.
        unsafe {
            let display = (glx.current_display)();
            if !display.is_null() {
                (glx.make_current)(display, 0, std::ptr::null_mut());
            }
        }
    }
}

/// Fails with a clear message when there is no display to open the window on.
pub fn check_display() -> Result<()> {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") {
        bail!(
            "the teleoperation window needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set; \
             run it on a desktop or under a virtual display (xvfb-run), or use --device script:FILE, which needs no window"
        );
    }
    Ok(())
}

/// The display variables that are set, as `NAME='value'`.
fn display_names() -> String {
    let set: Vec<String> = ["DISPLAY", "WAYLAND_DISPLAY"]
        .into_iter()
        .filter_map(|name| std::env::var(name).ok().filter(|v| !v.is_empty()).map(|v| format!("{name}='{v}'")))
        .collect();
    set.join(" and ")
}

/// Opens the window and runs the session until the window closes (Ctrl+Q or its close button).
pub fn run(
    session: &mut TeleopSession,
    scale: TeleopScale,
    mut hand: Option<Box<HandDevice>>,
    task: &str,
) -> Result<()> {
    let title = match &hand {
        Some(device) => format!("m4d teleop: {task} ({})", device.name()),
        None => format!("m4d teleop: {task} (keyboard)"),
    };
    let model = session.env().physics().model();
    // the viewer panics when the display offers no usable GL configuration; that is an error here
    let opened = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        MjViewer::builder().window_name(title.clone()).build_passive(model)
    }));
    let problem = match opened {
        Ok(Ok(viewer)) => Ok(viewer),
        Ok(Err(error)) => Err(format!("cannot open a window there ({error})")),
        Err(_) => Err("the display offers no usable OpenGL configuration".to_owned()),
    };
    let mut viewer = match problem {
        Ok(viewer) => viewer,
        Err(problem) => {
            // nothing was recorded: the dataset folder is left as it was
            session.abandon_recording();
            bail!(
                "the teleoperation window did not open on the display {}: {problem}; check that the display is \
                 reachable, or run under a virtual display (xvfb-run), or use --device script:FILE, which needs no window",
                display_names()
            );
        }
    };
    let keys = Arc::new(Mutex::new(Keys::default()));
    let hud = Arc::new(Mutex::new(session.hud()));
    {
        let (keys, hud) = (Arc::clone(&keys), Arc::clone(&hud));
        // the bindings' egui keys, looked up once (every binding names one: a unit test checks)
        let bound: Vec<(&'static str, egui::Key)> =
            KEY_BINDINGS.iter().filter_map(|b| egui::Key::from_name(b.key).map(|key| (b.key, key))).collect();
        viewer.add_ui_callback(move |ui, _| {
            let ctx = ui.ctx().clone();
            let mut keys = keys.lock().unwrap_or_else(PoisonError::into_inner);
            keys.held.clear();
            ctx.input(|input| {
                for &(name, key) in &bound {
                    if input.key_down(key) {
                        keys.held.insert(name);
                    }
                    if input.key_pressed(key) {
                        keys.pressed.push(name);
                    }
                }
            });
            let line = hud.lock().unwrap_or_else(PoisonError::into_inner).clone();
            egui::Area::new(egui::Id::new("m4d-teleop-hud")).anchor(egui::Align2::LEFT_BOTTOM, [8.0, -8.0]).show(
                &ctx,
                |ui| {
                    egui::Frame::popup(ui.style()).show(ui, |ui| ui.monospace(line));
                },
            );
        });
    }
    let mut mapper = KeyboardMapper::new(scale);
    let period = Duration::from_secs_f64(session.env().config().env_dt);
    let mut next_step = Instant::now();
    while viewer.running() {
        let now = Instant::now();
        if now >= next_step {
            let (held, pressed) = {
                let mut keys = keys.lock().unwrap_or_else(PoisonError::into_inner);
                (keys.held.clone(), std::mem::take(&mut keys.pressed))
            };
            let hand_input = match &mut hand {
                Some(device) => device.poll()?,
                None => HandInput::default(),
            };
            let command = mapper.command_with_hand(held.iter().copied(), pressed.iter().copied(), &hand_input);
            release_glx_context();
            if let Some(end) = session.tick(&command)? {
                println!("{end}");
                mapper.episode_started();
            }
            *hud.lock().unwrap_or_else(PoisonError::into_inner) = session.hud();
            // a slow step delays the next one rather than making the next ones hurry
            next_step = (next_step + period).max(now);
        }
        viewer.sync_data(session.env_mut().physics_mut().data_mut());
        viewer.render().map_err(|e| anyhow!("the teleoperation window failed to draw: {e}"))?;
        std::thread::sleep(next_step.saturating_duration_since(Instant::now()).min(FRAME));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_binding_names_an_egui_key() {
        for binding in &KEY_BINDINGS {
            assert!(egui::Key::from_name(binding.key).is_some(), "{} is no egui key", binding.key);
        }
    }
}
