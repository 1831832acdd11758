//! `m4d render`: one PNG per robot camera of a freshly reset scene.

use std::path::PathBuf;

use anyhow::Result;
use m4d_env::Env;

use super::SceneArgs;
use crate::output;

/// Arguments of `m4d render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Seed of the reset.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `m4d render`.
pub fn run(args: Args) -> Result<()> {
    let mut env = Env::new(args.scene.config())?;
    let (obs, _) = env.reset(args.seed)?;
    output::ensure_dir(&args.out)?;
    for image in &obs.images {
        let path = args.out.join(format!("{}.png", image.camera));
        output::write_png(&path, &output::to_rgb_image(image)?)?;
        println!("{}", path.display());
    }
    Ok(())
}
