//! Pictures for people: a frame as PNG, a sequence of frames as an animated
//! GIF at the reference's `render_fps` (20).

use std::borrow::Cow;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use super::Frame;
use super::palette::ALL_COLORS;
use super::raster::Rgb;

/// The reference's `metadata["render_fps"]`.
pub const RENDER_FPS: u16 = 20;
/// GIF frame delay in hundredths of a second (100 / 20).
const GIF_DELAY_CS: u16 = 100 / RENDER_FPS;

fn with_path(err: io::Error, what: &str, path: &Path) -> io::Error {
    io::Error::new(
        err.kind(),
        format!("cannot {what} {}: {err}", path.display()),
    )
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
        let file = File::create(path).map_err(|e| with_path(e, "create PNG file", path))?;
        let mut out = BufWriter::new(file);
        self.write_png(&mut out)
            .map_err(|e| with_path(e, "write PNG file", path))?;
        out.flush()
            .map_err(|e| with_path(e, "write PNG file", path))
    }
}

/// Maps frame colours to indices of a fixed global palette (the reference
/// colours and the sprite stand-ins); any other colour goes to the nearest
/// entry.
struct PaletteMap {
    colors: Vec<Rgb>,
    last: (Rgb, u8),
}

impl PaletteMap {
    fn new() -> Self {
        PaletteMap {
            colors: ALL_COLORS.to_vec(),
            last: (ALL_COLORS[0], 0),
        }
    }

    fn gif_palette(&self) -> Vec<u8> {
        self.colors.iter().flatten().copied().collect()
    }

    fn index(&mut self, c: Rgb) -> u8 {
        if c == self.last.0 {
            return self.last.1;
        }
        let distance =
            |p: &Rgb| -> i32 { (0..3).map(|k| (p[k] as i32 - c[k] as i32).pow(2)).sum() };
        let (i, _) = self
            .colors
            .iter()
            .enumerate()
            .min_by_key(|(_, p)| distance(p))
            .unwrap_or((0, &ALL_COLORS[0]));
        self.last = (c, i as u8);
        i as u8
    }
}

/// Records frames into an animated GIF (20 fps, loops forever). Each frame
/// after the first stores only the rectangle that changed, so an episode of
/// 125 frames takes little memory.
pub struct GifRecorder {
    width: usize,
    height: usize,
    encoder: gif::Encoder<Vec<u8>>,
    palette: PaletteMap,
    /// Palette indices of the last pushed frame.
    previous: Vec<u8>,
    current: Vec<u8>,
    frames: usize,
}

fn gif_error(err: gif::EncodingError) -> io::Error {
    match err {
        gif::EncodingError::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

impl GifRecorder {
    /// A recorder for frames of `width` x `height` (at most 65535 each, the
    /// GIF limit).
    pub fn new(width: usize, height: usize) -> io::Result<Self> {
        let (Ok(w), Ok(h)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("GIF frames are at most 65535 px a side; got {width} x {height}"),
            ));
        };
        let palette = PaletteMap::new();
        let mut encoder =
            gif::Encoder::new(Vec::new(), w, h, &palette.gif_palette()).map_err(gif_error)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error)?;
        Ok(GifRecorder {
            width,
            height,
            encoder,
            palette,
            previous: Vec::new(),
            current: vec![0; width * height],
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
                    "GIF recorder is {} x {} but the frame is {} x {}: record one piston count per file",
                    self.width, self.height, frame.width, frame.height
                ),
            ));
        }
        for (dst, px) in self.current.iter_mut().zip(frame.rgb.chunks_exact(3)) {
            *dst = self.palette.index([px[0], px[1], px[2]]);
        }
        let (x0, y0, x1, y1) = self.changed_box();
        let (w, h) = (x1 - x0, y1 - y0);
        let mut buffer = Vec::with_capacity(w * h);
        for y in y0..y1 {
            buffer.extend_from_slice(&self.current[y * self.width + x0..y * self.width + x1]);
        }
        let gif_frame = gif::Frame {
            delay: GIF_DELAY_CS,
            dispose: gif::DisposalMethod::Keep,
            left: x0 as u16,
            top: y0 as u16,
            width: w as u16,
            height: h as u16,
            buffer: Cow::Owned(buffer),
            ..gif::Frame::default()
        };
        self.encoder.write_frame(&gif_frame).map_err(gif_error)?;
        std::mem::swap(&mut self.previous, &mut self.current);
        if self.current.len() != self.previous.len() {
            self.current = vec![0; self.previous.len()];
        }
        self.frames += 1;
        Ok(())
    }

    /// The box [x0, x1) x [y0, y1) where `current` differs from `previous`:
    /// everything for the first frame, one pixel when nothing changed (a GIF
    /// frame cannot be empty).
    fn changed_box(&self) -> (usize, usize, usize, usize) {
        if self.previous.is_empty() {
            return (0, 0, self.width, self.height);
        }
        let (mut x0, mut y0, mut x1, mut y1) = (self.width, self.height, 0, 0);
        let rows = self
            .current
            .chunks_exact(self.width)
            .zip(self.previous.chunks_exact(self.width));
        for (y, (now, before)) in rows.enumerate() {
            if now == before {
                continue;
            }
            let first = now
                .iter()
                .zip(before)
                .position(|(a, b)| a != b)
                .unwrap_or(0);
            let last = now
                .iter()
                .zip(before)
                .rposition(|(a, b)| a != b)
                .unwrap_or(0);
            x0 = x0.min(first);
            x1 = x1.max(last + 1);
            y0 = y0.min(y);
            y1 = y + 1;
        }
        if x1 == 0 {
            (0, 0, 1, 1)
        } else {
            (x0, y0, x1, y1)
        }
    }

    /// Finishes the GIF and writes it to `path`.
    pub fn finish(self, path: &Path) -> io::Result<()> {
        let bytes = self.into_bytes()?;
        std::fs::write(path, bytes).map_err(|e| with_path(e, "write GIF file", path))
    }

    /// Finishes the GIF and returns its bytes.
    pub fn into_bytes(self) -> io::Result<Vec<u8>> {
        self.encoder.into_inner()
    }
}
