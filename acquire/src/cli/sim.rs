//! `hydrobench-acquire sim`: the virtual stands are the `hydrobench-sim` binary (crate
//! `hydrobench-stand`), so that the recorder links none of the stand twin's physics; this
//! command runs it with the same arguments, found beside this binary or else on `PATH`.

use std::ffi::OsString;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::Command;

use anyhow::{Result, anyhow, bail};

/// Arguments: those of `hydrobench-sim`, passed on as they are.
#[derive(clap::Args)]
#[command(disable_help_flag = true)]
pub struct Args {
    /// The arguments of hydrobench-sim (see hydrobench-sim --help).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    args: Vec<OsString>,
}

/// The binary's name.
const SIM: &str = "hydrobench-sim";

/// Replaces this process by `hydrobench-sim ARGS` (its exit code, signals and output are
/// then the command's own).
pub fn run(a: Args) -> Result<()> {
    let exe = sim_binary()?;
    let err = Command::new(&exe).args(&a.args).exec();
    Err(anyhow!(err).context(format!("running {}", exe.display())))
}

/// `hydrobench-sim` beside this binary, else the first on `PATH`.
fn sim_binary() -> Result<PathBuf> {
    let beside = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join(SIM)));
    let on_path = std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .map(|d| d.join(SIM));
    match beside.into_iter().chain(on_path).find(|p| p.is_file()) {
        Some(p) => Ok(p),
        None => bail!(
            "sim runs the {SIM} binary (the virtual stands, crate hydrobench-stand), which is neither beside this binary nor on PATH: build it with `cargo build --release -p hydrobench-stand` or install it with `cargo install --path acquire/stand` (the recorder itself links no stand physics)"
        ),
    }
}
