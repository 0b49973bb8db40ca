//! The command-line parts that the acquisition binaries share: `hydrobench-acquire`
//! (`record`, `import`, ...) and `hydrobench-sim` (the virtual stands) take the same stand
//! files, run metadata, tare, live, trigger and output flags, and show the same progress;
//! they write through one [`recorder::Recorder`] (plain or triggered, SIGHUP for the next
//! file).

mod files;
pub mod on_stop;
pub mod progress;
pub mod recorder;
pub mod setup;

use std::process::ExitCode;

/// The exit code of a command that ended with `result`: 0 done (also when the reader of
/// its output went away), 2 failed (clap's code for bad arguments too), the error chain
/// printed on stderr; after a complete recording, 3 when its report on stop failed and 1
/// when the drift gate failed ([`on_stop::AfterRecording`]).
pub fn exit_code(result: anyhow::Result<()>) -> ExitCode {
    Outcome::from(result).exit_code()
}

/// How a command ended.
enum Outcome {
    /// It did its work (an interrupted recording is finished and kept: that is done too).
    Done,
    /// The reader of its output went away (`info x.mcap | head -1`): what it wanted was
    /// written, so the command ends quietly, as ripgrep does.
    ClosedPipe,
    /// Bad input or a failure to run; the error and its causes are printed.
    Failed(anyhow::Error),
    /// The recording is complete, what `--report-on-stop` runs after it failed: exit 3
    /// when the report could not be made, 1 when the drift gate failed.
    AfterRecording(anyhow::Error, u8),
}

impl From<anyhow::Result<()>> for Outcome {
    fn from(result: anyhow::Result<()>) -> Outcome {
        match result {
            Ok(()) => Outcome::Done,
            Err(e) if is_closed_pipe(&e) => Outcome::ClosedPipe,
            Err(e) => match e.downcast_ref::<on_stop::AfterRecording>() {
                Some(on_stop::AfterRecording::ReportFailed(_)) => Outcome::AfterRecording(e, 3),
                Some(on_stop::AfterRecording::GateFailed(_)) => Outcome::AfterRecording(e, 1),
                None => Outcome::Failed(e),
            },
        }
    }
}

impl Outcome {
    /// 0 done (also for a closed pipe), 2 failed (clap's code for bad arguments too), 3 or 1
    /// after a complete recording.
    fn exit_code(self) -> ExitCode {
        match self {
            Outcome::Done | Outcome::ClosedPipe => ExitCode::SUCCESS,
            Outcome::Failed(e) => {
                status!("error: {e:#}");
                ExitCode::from(2)
            }
            Outcome::AfterRecording(e, code) => {
                status!("error: {e:#}");
                ExitCode::from(code)
            }
        }
    }
}

/// True when an I/O error in `e`'s chain is a broken pipe.
fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        let kind = match cause.downcast_ref::<std::io::Error>() {
            Some(io) => Some(io.kind()),
            None => cause
                .downcast_ref::<crate::Error>()
                .and_then(crate::Error::io_kind),
        };
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}
