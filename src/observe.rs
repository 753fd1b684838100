//! What a running study tells whoever watches it, as argmin's observers do:
//! the library emits [`Event`]s and never prints; the command line turns
//! them into progress bars and lines, tests record them.

use std::sync::Mutex;

/// One thing that happened.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A stage begins (`design`, `simulate`, `fit`, `charts`, `calibrate`,
    /// `confirm`, `refine`, `uncertainty`, `report`), with a count of its
    /// units of work when known.
    StageStarted { stage: String, total: Option<u64> },
    /// One unit of the current stage is done (a run, a bootstrap resample).
    Progress {
        stage: String,
        done: u64,
        note: String,
    },
    /// A stage is over, with a line that sums it up.
    StageFinished { stage: String, summary: String },
    /// Something worth a line of its own.
    Message(String),
    /// Something a reader should not miss (a run failed, a chart not drawn).
    Warning(String),
}

/// Whoever watches a study.
pub trait Observer: Sync {
    fn event(&self, e: Event);
}

impl dyn Observer + '_ {
    /// A line worth saying.
    pub fn message(&self, text: impl Into<String>) {
        self.event(Event::Message(text.into()));
    }
}

/// Watches nothing.
pub struct Silent;

impl Observer for Silent {
    fn event(&self, _: Event) {}
}

/// Keeps every event (for tests).
#[derive(Default)]
pub struct Recorder {
    pub events: Mutex<Vec<Event>>,
}

impl Observer for Recorder {
    fn event(&self, e: Event) {
        self.events.lock().expect("no poisoned lock").push(e);
    }
}

impl Recorder {
    /// The messages and warnings, in order.
    pub fn lines(&self) -> Vec<String> {
        self.events
            .lock()
            .expect("no poisoned lock")
            .iter()
            .filter_map(|e| match e {
                Event::Message(m) => Some(m.clone()),
                Event::Warning(w) => Some(format!("warning: {w}")),
                Event::StageFinished { stage, summary } => Some(format!("{stage}: {summary}")),
                _ => None,
            })
            .collect()
    }
}
