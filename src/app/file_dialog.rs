//! The in-window file dialog: a path field and the folder's listing, for a
//! DEM, an area or no-fly zones.

use std::path::PathBuf;

use crate::ui::tools::OpenWhat;

/// The dialog's state while it is open.
pub struct FileDialog {
    dir: PathBuf,
    path: String,
    /// What the chosen file is opened as.
    pub what: OpenWhat,
}

/// What the user did with the dialog this frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Still choosing.
    Open,
    /// Closed or cancelled.
    Closed,
    /// This file chosen, to open as [`FileDialog::what`].
    Chosen(PathBuf),
}

impl FileDialog {
    /// A dialog in the current directory.
    pub fn new(what: OpenWhat) -> FileDialog {
        let dir = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/"));
        FileDialog {
            path: dir.display().to_string(),
            dir,
            what,
        }
    }

    /// Shows the dialog as a window over `ctx`.
    pub fn show(&mut self, ctx: &egui::Context) -> Outcome {
        let mut open = true;
        let mut outcome = Outcome::Open;
        let title = match self.what {
            OpenWhat::Zones => "Open no-fly zones",
            OpenWhat::Area => "Open area",
            OpenWhat::Dem => "Open DEM",
        };
        egui::Window::new(title)
            .open(&mut open)
            .default_width(420.0)
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    ui.text_edit_singleline(&mut self.path);
                    if ui.button("open").clicked() {
                        outcome = Outcome::Chosen(PathBuf::from(self.path.trim()));
                    }
                    if ui.button("cancel").clicked() {
                        outcome = Outcome::Closed;
                    }
                });
                ui.label(self.dir.display().to_string());
                egui::ScrollArea::vertical()
                    .max_height(300.0)
                    .show(ui, |ui| self.listing(ui));
            });
        match outcome {
            Outcome::Open if !open => Outcome::Closed,
            o => o,
        }
    }

    /// The folder's entries: a folder is entered, a file fills the path.
    fn listing(&mut self, ui: &mut egui::Ui) {
        if ui.button("..").clicked() {
            if let Some(up) = self.dir.parent() {
                self.dir = up.to_path_buf();
            }
        }
        let mut entries: Vec<_> = std::fs::read_dir(&self.dir)
            .map(|r| r.filter_map(|e| e.ok()).map(|e| e.path()).collect())
            .unwrap_or_default();
        entries.sort();
        for e in entries {
            let name = e
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into());
            if e.is_dir() {
                if ui.button(format!("📁 {name}")).clicked() {
                    self.dir = e.clone();
                }
            } else if ui.selectable_label(false, name).clicked() {
                self.path = e.display().to_string();
            }
        }
    }
}
