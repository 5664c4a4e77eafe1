//! Pixel windows: the rectangle of the frame a region render (`--crop`) covers. Every
//! camera sample keeps the seed and sequence of its pixel in the full frame, so a window's
//! pixels are bit for bit the full render's; the film holds the window alone, and the EXR
//! places it in the frame by its data window.

/// Pixels [x0, x1) × [y0, y1) of a frame, row 0 at the top (default: none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct PixelWindow {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl PixelWindow {
    /// The whole of a `width` x `height` frame.
    pub fn full(width: u32, height: u32) -> Self {
        Self {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// Parses `x0,y0,x1,y1` (pixels, half-open, x1 > x0 and y1 > y0).
    pub fn parse(s: &str) -> Result<Self, String> {
        let v: Vec<u32> = s
            .split(',')
            .map(|w| w.trim().parse::<u32>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{s}: expected x0,y0,x1,y1 in pixels ({e})"))?;
        let [x0, y0, x1, y1] = v[..] else {
            return Err(format!("{s}: expected four numbers x0,y0,x1,y1"));
        };
        if x1 <= x0 || y1 <= y0 {
            return Err(format!("{s}: empty window (x1 must exceed x0, y1 y0)"));
        }
        Ok(Self { x0, y0, x1, y1 })
    }

    /// Columns.
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    /// Rows.
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// Pixels.
    pub fn len(&self) -> u32 {
        self.width() * self.height()
    }

    /// Whether the window has no pixel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the window lies within a `width` x `height` frame.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        self.x1 <= width && self.y1 <= height
    }

    /// Whether it shares a pixel with `other`.
    pub fn overlaps(&self, other: &PixelWindow) -> bool {
        self.x0 < other.x1 && other.x0 < self.x1 && self.y0 < other.y1 && other.y0 < self.y1
    }

    /// The frame index (row-major in a frame `frame_width` wide) of the window's pixel
    /// `local` (row-major in the window).
    #[inline]
    pub fn frame_index(&self, local: u32, frame_width: u32) -> u32 {
        (self.y0 + local / self.width()) * frame_width + self.x0 + local % self.width()
    }

    /// The window's index of the frame's pixel `index` (which must lie in it).
    #[inline]
    pub fn local_index(&self, index: u32, frame_width: u32) -> u32 {
        let (x, y) = (index % frame_width, index / frame_width);
        (y - self.y0) * self.width() + x - self.x0
    }

    /// `x0,y0,x1,y1`, as `--crop` takes it.
    pub fn to_arg(&self) -> String {
        format!("{},{},{},{}", self.x0, self.y0, self.x1, self.y1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_map_between_window_and_frame() {
        let w = PixelWindow::parse("3, 2,7,5").unwrap();
        assert_eq!((w.width(), w.height(), w.len()), (4, 3, 12));
        for local in 0..w.len() {
            let i = w.frame_index(local, 10);
            assert!((3..7).contains(&(i % 10)) && (2..5).contains(&(i / 10)));
            assert_eq!(w.local_index(i, 10), local);
        }
        assert!(PixelWindow::parse("1,1,1,4").is_err() && PixelWindow::parse("1,2,3").is_err());
        assert!(w.overlaps(&PixelWindow::parse("6,4,9,9").unwrap()));
        assert!(!w.overlaps(&PixelWindow::parse("7,0,9,9").unwrap()));
    }
}
