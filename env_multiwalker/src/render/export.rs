//! Pictures for people: a frame as PNG, frames as an animated GIF at the
//! reference's `render_fps` (its `FPS`, 50) or a K-th of it.

use std::borrow::Cow;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use super::Frame;
use super::palette::ALL_COLORS;
use super::raster::Rgb;
use crate::consts::FPS;

/// The GIF delay of one environment step, in hundredths of a second.
const STEP_CS: u16 = (100.0 / FPS) as u16;

fn with_path(err: io::Error, what: &str, path: &Path) -> io::Error {
    io::Error::new(
        err.kind(),
        format!("cannot {what} {}: {err}", path.display()),
    )
}

/// Creates `path`, naming it in the error (a missing folder, say).
fn create(path: &Path, what: &str) -> io::Result<BufWriter<File>> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| with_path(e, &format!("create {what} file"), path))
}

impl Frame {
    /// Encodes the frame as an 8-bit RGB PNG into `out`.
    pub fn write_png<W: Write>(&self, out: W) -> io::Result<()> {
        let mut encoder = png::Encoder::new(out, self.width as u32, self.height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&self.rgb)?;
        writer.finish()?;
        Ok(())
    }

    /// The frame as PNG bytes.
    pub fn encode_png(&self) -> io::Result<Vec<u8>> {
        let mut bytes = Vec::new();
        self.write_png(&mut bytes)?;
        Ok(bytes)
    }

    /// Writes the frame to a PNG file.
    pub fn save_png(&self, path: &Path) -> io::Result<()> {
        let mut out = create(path, "PNG")?;
        self.write_png(&mut out)
            .and_then(|()| out.flush())
            .map_err(|e| with_path(e, "write PNG file", path))
    }
}

fn gif_error(err: gif::EncodingError) -> io::Error {
    match err {
        gif::EncodingError::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

/// The palette index of a colour: its entry in [`ALL_COLORS`], or the
/// nearest entry (no frame of the scene has other colours, but a frame
/// written by hand may).
fn index_of(c: Rgb) -> u8 {
    if let Some(i) = ALL_COLORS.iter().position(|&p| p == c) {
        return i as u8;
    }
    let distance = |p: &Rgb| -> i32 {
        (0..3)
            .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2))
            .sum()
    };
    (0..ALL_COLORS.len())
        .min_by_key(|&i| distance(&ALL_COLORS[i]))
        .unwrap_or(0) as u8
}

/// Streams frames into an animated GIF that loops forever, on the scene's
/// fixed palette. Each frame is stored whole: the viewport scrolls, so
/// little of a frame stays as it was.
pub struct GifRecorder<W: Write> {
    encoder: gif::Encoder<W>,
    width: usize,
    height: usize,
    delay_cs: u16,
    indices: Vec<u8>,
    frames: usize,
}

impl GifRecorder<BufWriter<File>> {
    /// A recorder writing to a new file at `path` (created now, so a bad
    /// path fails before any episode is played), one frame per `every`
    /// environment steps.
    pub fn create(path: &Path, width: usize, height: usize, every: u32) -> io::Result<Self> {
        let out = create(path, "GIF")?;
        Self::new(out, width, height, every).map_err(|e| with_path(e, "write GIF file", path))
    }
}

impl<W: Write> GifRecorder<W> {
    /// A recorder for frames of `width` x `height` (at most 65535 a side,
    /// the GIF limit) shown `every` environment steps apart (1 or more).
    pub fn new(out: W, width: usize, height: usize, every: u32) -> io::Result<Self> {
        let (Ok(w), Ok(h)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("GIF frames are at most 65535 px a side; got {width} x {height}"),
            ));
        };
        let delay_cs = u16::try_from(every)
            .ok()
            .filter(|&k| k >= 1)
            .and_then(|k| k.checked_mul(STEP_CS))
            .ok_or_else(|| {
                io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!(
                        "a GIF frame every {every} steps: expected 1 to {}",
                        u16::MAX / STEP_CS
                    ),
                )
            })?;
        let palette: Vec<u8> = ALL_COLORS.iter().flatten().copied().collect();
        let mut encoder = gif::Encoder::new(out, w, h, &palette).map_err(gif_error)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error)?;
        Ok(GifRecorder {
            encoder,
            width,
            height,
            delay_cs,
            indices: vec![0; width * height],
            frames: 0,
        })
    }

    /// Frames pushed so far.
    pub fn len(&self) -> usize {
        self.frames
    }

    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }

    /// Appends a frame (it must have the recorder's size).
    pub fn push(&mut self, frame: &Frame) -> io::Result<()> {
        if frame.width != self.width || frame.height != self.height {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "the GIF is {} x {} but the frame is {} x {}",
                    self.width, self.height, frame.width, frame.height
                ),
            ));
        }
        // Frames are mostly long runs of one colour: remember the last.
        let mut last: Option<(Rgb, u8)> = None;
        for (dst, px) in self.indices.iter_mut().zip(frame.rgb.chunks_exact(3)) {
            let c = [px[0], px[1], px[2]];
            *dst = match last {
                Some((seen, i)) if seen == c => i,
                _ => {
                    let i = index_of(c);
                    last = Some((c, i));
                    i
                }
            };
        }
        let gif_frame = gif::Frame {
            delay: self.delay_cs,
            width: self.width as u16,
            height: self.height as u16,
            buffer: Cow::Borrowed(&self.indices),
            ..gif::Frame::default()
        };
        self.encoder.write_frame(&gif_frame).map_err(gif_error)?;
        self.frames += 1;
        Ok(())
    }

    /// Writes the GIF's trailer and returns the writer, flushed.
    pub fn finish(self) -> io::Result<W> {
        let mut out = self.encoder.into_inner()?;
        out.flush()?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_scene_colour_is_its_own_palette_entry_and_others_go_to_the_nearest() {
        for (i, &c) in ALL_COLORS.iter().enumerate() {
            assert_eq!(usize::from(index_of(c)), i, "{c:?}");
        }
        assert_eq!(
            index_of([250, 2, 3]),
            index_of(super::super::palette::LIDAR)
        );
    }

    #[test]
    fn a_frame_every_zero_steps_is_refused() {
        let err = GifRecorder::new(Vec::new(), 4, 4, 0)
            .err()
            .expect("refused");
        assert!(err.to_string().contains("every 0 steps"), "{err}");
    }
}
