//! A floor from an image (`[floor] image`, ARGoS's `<floor source="image">`): the one home of
//! how a file becomes grey levels and how a point of the arena picks a pixel, both as ARGoS 3
//! does it (`CFloorColorFromImageFile` in `floor_entity.cpp`, FreeImage underneath).
//!
//! Decoded once per simulating process and shared by every robot's ground sensors through the
//! arena. Each pixel is kept as the one number ARGoS derives from its colour,
//! `CColor::ToGrayScale`'s single-precision `0.299 R + 0.587 G + 0.114 B`, so that a reading
//! is that number over 255 with nothing recomputed and the colour itself never stored.

use std::fmt;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageReader, Limits};

use crate::sim::limits::MAX_FLOOR_IMAGE_PIXELS;

/// An image floor's grey levels, row 0 at the arena's low y (FreeImage's bottom-up rows).
#[derive(Clone, PartialEq)]
pub struct FloorImage {
    width: u32,
    height: u32,
    /// `ToGrayScale` of each pixel (0 to 255, single precision), row by row from the bottom.
    grey: Box<[f32]>,
}

impl fmt::Debug for FloorImage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "FloorImage({}x{})", self.width, self.height)
    }
}

/// Why an image floor cannot be read; the message names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("floor image `{}`: {problem}", path.display())]
pub struct FloorImageError {
    pub path: PathBuf,
    pub problem: String,
}

/// ARGoS's `CColor::ToGrayScale` of one pixel, in single precision as ARGoS computes it.
pub fn argos_grey(r: u8, g: u8, b: u8) -> f32 {
    0.299f32 * f32::from(r) + 0.587f32 * f32::from(g) + 0.114f32 * f32::from(b)
}

impl FloorImage {
    /// Reads and decodes `path`. The header is checked against [`MAX_FLOOR_IMAGE_PIXELS`]
    /// before any pixel is decoded, so a huge image costs nothing but its header.
    pub fn load(path: &Path) -> Result<FloorImage, FloorImageError> {
        let fail = |problem: String| FloorImageError {
            path: path.to_path_buf(),
            problem,
        };
        if path.is_dir() {
            return Err(fail("is a folder, not an image file".into()));
        }
        let file = std::fs::File::open(path).map_err(|e| fail(format!("cannot be opened: {e}")))?;
        let reader = ImageReader::new(BufReader::new(file))
            .with_guessed_format()
            .map_err(|e| fail(format!("cannot be read: {e}")))?;
        if reader.format().is_none() {
            return Err(fail(
                "is not an image of a format the floor reads (PNG, JPEG, BMP, TGA)".into(),
            ));
        }
        let (w, h) = {
            let file =
                std::fs::File::open(path).map_err(|e| fail(format!("cannot be opened: {e}")))?;
            ImageReader::new(BufReader::new(file))
                .with_guessed_format()
                .map_err(|e| fail(format!("cannot be read: {e}")))?
                .into_dimensions()
                .map_err(|e| fail(format!("has no readable header: {e}")))?
        };
        let pixels = u64::from(w) * u64::from(h);
        if pixels > MAX_FLOOR_IMAGE_PIXELS {
            return Err(fail(format!(
                "{w}x{h} is {pixels} pixels, more than MAX_FLOOR_IMAGE_PIXELS ({MAX_FLOOR_IMAGE_PIXELS})"
            )));
        }
        let mut reader = reader;
        let mut limits = Limits::default();
        limits.max_image_width = Some(w);
        limits.max_image_height = Some(h);
        // The decoded pixels (at most 16 bytes each) and the decoder's own buffers.
        limits.max_alloc = Some(pixels.saturating_mul(16).saturating_add(1 << 26));
        reader.limits(limits);
        let decoded = reader
            .decode()
            .map_err(|e| fail(format!("cannot be decoded: {e}")))?;
        FloorImage::from_decoded(&decoded).map_err(fail)
    }

    /// The grey levels of a decoded image, as FreeImage hands ARGoS its colours: 8-bit grey
    /// and palette images through their (grey) palette, colour images by their red, green and
    /// blue, alpha ignored. ARGoS reads no pixel of an image of 16 bits or more per channel.
    pub fn from_decoded(img: &DynamicImage) -> Result<FloorImage, String> {
        let (width, height) = (img.width(), img.height());
        if width == 0 || height == 0 {
            return Err(format!("{width}x{height} has no pixels"));
        }
        let grey: Vec<f32> = match img {
            DynamicImage::ImageLuma8(g) => {
                g.pixels().map(|p| argos_grey(p[0], p[0], p[0])).collect()
            }
            DynamicImage::ImageLumaA8(g) => {
                g.pixels().map(|p| argos_grey(p[0], p[0], p[0])).collect()
            }
            DynamicImage::ImageRgb8(c) => {
                c.pixels().map(|p| argos_grey(p[0], p[1], p[2])).collect()
            }
            DynamicImage::ImageRgba8(c) => {
                c.pixels().map(|p| argos_grey(p[0], p[1], p[2])).collect()
            }
            other => {
                return Err(format!(
                    "{:?} pixels: only images of 8 bits per channel are read, as ARGoS reads them",
                    other.color()
                ));
            }
        };
        // The file's rows run from the top; FreeImage's, and so ARGoS's y, from the bottom.
        let w = width as usize;
        let grey: Box<[f32]> = grey.chunks_exact(w).rev().flatten().copied().collect();
        Ok(FloorImage {
            width,
            height,
            grey,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixel under `(x, y)` in an arena of `size` metres, as ARGoS maps it: the image
    /// stretched over `[-size/2, size/2]` about the origin whatever the arena's centre, the
    /// index truncated toward zero (so a point on a boundary reads the pixel on its +x / +y
    /// side, and one less than a pixel beyond the low edges reads the edge pixel). `None` where
    /// ARGoS stops with "Unable to access image pixel".
    pub fn pixel(&self, size: [f64; 2], x: f64, y: f64) -> Option<(u32, u32)> {
        let index = |p: f64, side: f64, n: u32| {
            let v = ((p + side * 0.5) * (f64::from(n) / side)).trunc();
            (v >= 0.0 && v < f64::from(n)).then_some(v as u32)
        };
        Some((
            index(x, size[0], self.width)?,
            index(y, size[1], self.height)?,
        ))
    }

    /// The ground reading at `(x, y)` (ARGoS's `ToGrayScale() / 255`), 0 black to 1 white.
    /// Where ARGoS would stop with an error (beyond the image's +x or +y edge, or more than a
    /// pixel beyond its low edges) the world reads the nearest edge pixel: a run goes on.
    pub fn reading(&self, size: [f64; 2], x: f64, y: f64) -> f64 {
        let (px, py) = self.pixel(size, x, y).unwrap_or_else(|| {
            let clamp = |p: f64, side: f64, n: u32| {
                let v = ((p + side * 0.5) * (f64::from(n) / side)).trunc();
                // NaN (a non-finite pose) reads pixel 0.
                v.clamp(0.0, f64::from(n - 1)) as u32
            };
            (
                clamp(x, size[0], self.width),
                clamp(y, size[1], self.height),
            )
        });
        f64::from(self.grey[py as usize * self.width as usize + px as usize]) / 255.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, Luma, Rgb, RgbImage};

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("chainsim-floor-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn golden_floor(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/data/argos-golden/generator/floors")
            .join(name)
    }

    #[test]
    fn grey_is_argos_single_precision_sum() {
        // (120,180,60): 0.299f*120 + 0.587f*180 + 0.114f*60, each step in f32.
        let want = (0.299f32 * 120.0 + 0.587f32 * 180.0) + 0.114f32 * 60.0;
        assert_eq!(argos_grey(120, 180, 60), want);
        assert_eq!(argos_grey(0, 0, 0), 0.0);
    }

    #[test]
    fn rows_from_the_bottom_and_truncated_indices() {
        // 2x2: top row black, white; bottom row grey 100, grey 200.
        let mut img = GrayImage::new(2, 2);
        img.put_pixel(0, 0, Luma([0]));
        img.put_pixel(1, 0, Luma([255]));
        img.put_pixel(0, 1, Luma([100]));
        img.put_pixel(1, 1, Luma([200]));
        let f = FloorImage::from_decoded(&DynamicImage::ImageLuma8(img)).unwrap();
        let size = [4.0, 4.0];
        let g = |v: u8| f64::from(argos_grey(v, v, v)) / 255.0;
        assert_eq!(f.reading(size, -1.0, 1.0), g(0));
        assert_eq!(f.reading(size, 1.0, 1.0), g(255));
        assert_eq!(f.reading(size, -1.0, -1.0), g(100));
        // On the boundary x = 0: the +x pixel.
        assert_eq!(f.pixel(size, 0.0, -1.0), Some((1, 0)));
        // Less than a pixel beyond -x: truncates to the edge pixel.
        assert_eq!(f.pixel(size, -2.5, -1.0), Some((0, 0)));
        // On the +x edge and a pixel beyond -x: ARGoS stops; the world clamps.
        assert_eq!(f.pixel(size, 2.0, 0.5), None);
        assert_eq!(f.pixel(size, -4.1, 0.5), None);
        assert_eq!(f.reading(size, 2.0, 1.0), g(255));
        assert_eq!(f.reading(size, -9.0, -9.0), g(100));
        assert_eq!(f.reading(size, f64::NAN, 1.0), g(0));
    }

    #[test]
    fn colour_file_decodes() {
        let p = tmp("colour.png");
        RgbImage::from_pixel(3, 2, Rgb([120, 180, 60]))
            .save(&p)
            .unwrap();
        let f = FloorImage::load(&p).unwrap();
        assert_eq!((f.width(), f.height()), (3, 2));
        assert_eq!(
            f.reading([1.0, 1.0], 0.0, 0.0),
            f64::from(argos_grey(120, 180, 60)) / 255.0
        );
    }

    #[test]
    fn every_golden_floor_decodes() {
        for (name, size) in [
            ("pattern_8x8.png", (8, 8)),
            ("grey_6x4.png", (6, 4)),
            ("checker_16x16_1bit.png", (16, 16)),
            ("rgba_2x2.png", (2, 2)),
            ("plain_1x1.png", (1, 1)),
        ] {
            let f = FloorImage::load(&golden_floor(name)).unwrap();
            assert_eq!((f.width(), f.height()), size, "{name}");
        }
    }

    fn refused(p: &Path, words: &str) {
        let e = FloorImage::load(p).unwrap_err();
        let text = e.to_string();
        assert!(text.contains(&p.display().to_string()), "{text}");
        assert!(text.contains(words), "{text}");
    }

    #[test]
    fn missing_file_is_refused() {
        refused(&tmp("no-such.png"), "cannot be opened");
    }

    #[test]
    fn folder_is_refused() {
        let d = tmp("a-folder.png");
        std::fs::create_dir_all(&d).unwrap();
        refused(&d, "is a folder");
    }

    #[test]
    fn not_an_image_is_refused() {
        let p = tmp("text.png");
        std::fs::write(&p, "floor = \"white\"\n").unwrap();
        refused(&p, "is not an image");
    }

    #[test]
    fn truncated_image_is_refused() {
        let full = std::fs::read(golden_floor("pattern_8x8.png")).unwrap();
        let p = tmp("truncated.png");
        std::fs::write(&p, &full[..full.len() / 2]).unwrap();
        refused(&p, "cannot be decoded");
    }

    #[test]
    fn huge_image_is_refused_from_its_header() {
        // A BMP header claiming 20000 x 20000 pixels of 24 bits and no pixel data: the limit
        // is checked before anything of that size is allocated.
        let mut bmp = Vec::new();
        bmp.extend_from_slice(b"BM");
        bmp.extend_from_slice(&54u32.to_le_bytes());
        bmp.extend_from_slice(&0u32.to_le_bytes());
        bmp.extend_from_slice(&54u32.to_le_bytes());
        bmp.extend_from_slice(&40u32.to_le_bytes());
        bmp.extend_from_slice(&20_000i32.to_le_bytes());
        bmp.extend_from_slice(&20_000i32.to_le_bytes());
        bmp.extend_from_slice(&1u16.to_le_bytes());
        bmp.extend_from_slice(&24u16.to_le_bytes());
        bmp.extend_from_slice(&[0; 24]);
        let p = tmp("huge.bmp");
        std::fs::write(&p, &bmp).unwrap();
        refused(&p, "MAX_FLOOR_IMAGE_PIXELS");
    }

    #[test]
    fn sixteen_bit_images_are_refused() {
        let img = image::ImageBuffer::<Luma<u16>, Vec<u16>>::new(2, 2);
        let e = FloorImage::from_decoded(&DynamicImage::ImageLuma16(img)).unwrap_err();
        assert!(e.contains("8 bits per channel"), "{e}");
    }
}
