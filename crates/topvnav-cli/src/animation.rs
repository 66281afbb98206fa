//! Episode animations: the egocentric RGB beside the growing top-view map, one frame per
//! step, as an animated GIF small enough to share (half-resolution camera, 240 px map).

use anyhow::{Context, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};
use std::io::BufWriter;
use std::path::Path;
use topvnav_core::acting::agent::Agent;
use topvnav_core::prompting::avpg::{self, AvpgOptions};
use topvnav_core::Observation;
use topvnav_eval::run::{EnvError, Watcher};
use topvnav_files::Streamed;

/// An animation being written.
pub struct Animation {
    encoder: GifEncoder<BufWriter<Shared>>,
    file: Shared,
    frames: usize,
}

/// The file the encoder writes, shared with [`Animation::finish`], which moves it into place
/// once the encoder has written its end.
#[derive(Clone)]
struct Shared(std::sync::Arc<std::sync::Mutex<Option<Streamed>>>);

impl std::io::Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut f = self.0.lock().map_err(|_| std::io::Error::other("poisoned"))?;
        f.as_mut().map_or_else(|| Err(std::io::Error::other("the animation is finished")), |f| f.write(buf))
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let mut f = self.0.lock().map_err(|_| std::io::Error::other("poisoned"))?;
        f.as_mut().map_or(Ok(()), std::io::Write::flush)
    }
}

/// Map panel side, pixels.
const MAP: u32 = 240;

impl Animation {
    /// Starts a GIF at `path`.
    pub fn create(path: &Path) -> Result<Self> {
        // Written beside and moved into place when finished: never half a GIF, never
        // through a link.
        let file = Shared(std::sync::Arc::new(std::sync::Mutex::new(Some(Streamed::create(path)?))));
        let mut encoder = GifEncoder::new_with_speed(BufWriter::new(file.clone()), 30);
        encoder.set_repeat(Repeat::Infinite).context("cannot start the GIF")?;
        Ok(Self { encoder, file, frames: 0 })
    }

    /// Adds the frame of one step.
    pub fn frame(&mut self, obs: &Observation, agent: &Agent) -> Result<()> {
        let (w, h) = (obs.rgb.width / 2, obs.rgb.height / 2);
        let mut img = RgbaImage::new(w + MAP, h.max(MAP));
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0u32; 3];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let p = obs.rgb.get(2 * x + dx, 2 * y + dy);
                    for k in 0..3 {
                        acc[k] += u32::from(p[k]);
                    }
                }
                img.put_pixel(x, y, image::Rgba([(acc[0] / 4) as u8, (acc[1] / 4) as u8, (acc[2] / 4) as u8, 255]));
            }
        }
        if let Some(scene) = agent.avpg_scene(&[]) {
            let opts = AvpgOptions {
                width: MAP,
                height: MAP,
                legend: false,
                grid: false,
                text_boxes: false,
                ..AvpgOptions::default()
            };
            let (m, _) = avpg::render(&scene, avpg::default_view(&scene, &opts), &opts);
            for y in 0..MAP {
                for x in 0..MAP {
                    let p = m.get(x, y);
                    img.put_pixel(w + x, y, image::Rgba([p[0], p[1], p[2], 255]));
                }
            }
        }
        self.encoder
            .encode_frame(Frame::from_parts(img, 0, 0, Delay::from_numer_denom_ms(120, 1)))
            .context("cannot write a GIF frame")?;
        self.frames += 1;
        Ok(())
    }

    /// An animation at `path` as the evaluation loop's watcher of an episode.
    pub fn watcher(path: &std::path::Path) -> Result<Box<dyn Watcher>, EnvError> {
        Ok(Box::new(Self::create(path).map_err(|e| EnvError(format!("{e:#}")))?))
    }

    /// Finishes the file; returns the number of frames.
    pub fn finish(self) -> Result<usize> {
        // Dropping the encoder writes the GIF's end and flushes the buffer into the file.
        drop(self.encoder);
        let file = self.file.0.lock().map_err(|_| anyhow::anyhow!("the animation's file is poisoned"))?.take();
        if let Some(f) = file {
            f.finish()?;
        }
        Ok(self.frames)
    }
}

impl Watcher for Animation {
    fn after_step(&mut self, obs: &Observation, agent: &Agent) -> Result<(), EnvError> {
        self.frame(obs, agent).map_err(|e| EnvError(format!("{e:#}")))
    }

    fn finish(self: Box<Self>) -> Result<(), EnvError> {
        (*self).finish().map(drop).map_err(|e| EnvError(format!("{e:#}")))
    }
}
