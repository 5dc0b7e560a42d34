//! [`Emitter`]: where the supervisor's events go (stderr when loud or verbose, and the
//! recorder) and where its messages go (the recorder).

use super::{EventKind, RunRecorder, SupervisorEvent};
use rt_shell::clock::mono_ns;
use wire::BusMessage;

pub(super) struct Emitter<'a> {
    pub(super) rec: Option<&'a mut dyn RunRecorder>,
    pub(super) verbose: bool,
}

impl Emitter<'_> {
    pub(super) fn event(&mut self, kind: EventKind) {
        let e = SupervisorEvent {
            mono_ns: mono_ns(),
            kind,
        };
        let loud = matches!(
            e.kind,
            EventKind::Warning { .. }
                | EventKind::Failure { .. }
                | EventKind::StaleCleaned { .. }
                | EventKind::SafeState
                | EventKind::ChildExit {
                    expected: false,
                    ..
                }
        );
        if loud || self.verbose {
            eprintln!("supervisor: {e}");
        }
        if let Some(r) = self.rec.as_deref_mut() {
            r.event(&e);
        }
    }

    pub(super) fn message(&mut self, t: u64, m: &BusMessage) {
        if let Some(r) = self.rec.as_deref_mut() {
            r.message(t, m);
        }
    }
}
