//! The command line's observer: a progress bar per stage with a count, a
//! line for every stage summary, message and warning (warnings on standard
//! error); `--quiet` hides the bars only.

use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};

use crate::observe::{Event, Observer};

pub struct Console {
    quiet: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Console {
    pub fn new(quiet: bool) -> Self {
        Console {
            quiet,
            bar: Mutex::new(None),
        }
    }

    fn println(&self, line: &str) {
        match self.bar.lock().expect("no poisoned lock").as_ref() {
            Some(pb) => pb.println(line),
            None => crate::say!("{line}"),
        }
    }
}

impl Observer for Console {
    fn event(&self, e: Event) {
        match e {
            Event::StageStarted { stage, total } => {
                if self.quiet {
                    return;
                }
                let pb = ProgressBar::new(total.unwrap_or(0));
                pb.set_style(
                    ProgressStyle::with_template(
                        "{prefix:>10} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                pb.set_prefix(stage);
                *self.bar.lock().expect("no poisoned lock") = Some(pb);
            }
            Event::Progress { done, note, .. } => {
                if let Some(pb) = self.bar.lock().expect("no poisoned lock").as_ref() {
                    pb.set_position(done);
                    pb.set_message(note);
                }
            }
            Event::StageFinished { stage, summary } => {
                if let Some(pb) = self.bar.lock().expect("no poisoned lock").take() {
                    pb.finish_and_clear();
                }
                crate::say!("{stage}: {summary}");
            }
            Event::Message(m) => self.println(m.trim_end()),
            Event::Warning(w) => match self.bar.lock().expect("no poisoned lock").as_ref() {
                Some(pb) => pb.suspend(|| crate::say_err!("warning: {w}")),
                None => crate::say_err!("warning: {w}"),
            },
        }
    }
}
