//! The system's file dialog (rfd), on a thread of its own: it blocks until the user
//! chooses, and the window keeps drawing meanwhile.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError};

#[derive(Default)]
pub(super) struct FileDialog {
    /// The dialog's answer while it is open (`None` inside: cancelled).
    answer: Option<Receiver<Option<PathBuf>>>,
}

impl FileDialog {
    /// Opens the dialog in `dir` unless it is open already; `wake` redraws the window
    /// when the user has chosen.
    pub(super) fn open(
        &mut self,
        dir: PathBuf,
        wake: impl Fn() + Send + 'static,
    ) -> Result<(), String> {
        if self.answer.is_some() {
            return Ok(());
        }
        // On Linux the dialog is the desktop portal's, reached over the D-Bus session bus;
        // without one (a bare X server, CI) rfd could only answer "cancelled".
        if cfg!(all(unix, not(target_os = "macos")))
            && std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_none()
        {
            return Err(
                "no file dialog here (it needs a desktop portal on the D-Bus session bus): \
                 type the path above, or drop the file on the window"
                    .into(),
            );
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("bubble-file-dialog".into())
            .spawn(move || {
                let pick = rfd::FileDialog::new()
                    .set_title("Open a scene, mesh or environment")
                    .set_directory(dir)
                    .add_filter(
                        "scene, mesh or environment",
                        &["toml", "glb", "gltf", "dae", "obj", "exr", "hdr"],
                    )
                    .pick_file();
                let _ = tx.send(pick);
                wake();
            });
        match spawned {
            Ok(_) => {
                self.answer = Some(rx);
                Ok(())
            }
            Err(e) => Err(format!("cannot open the file dialog: {e}")),
        }
    }

    /// The file chosen, once the dialog has closed with one.
    pub(super) fn poll(&mut self) -> Option<PathBuf> {
        let rx = self.answer.as_ref()?;
        match rx.try_recv() {
            Ok(pick) => {
                self.answer = None;
                pick
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.answer = None;
                None
            }
        }
    }
}
