//! Label placement: first come, first placed; a label that would overlap one already placed
//! is left off (the legend lists it) rather than drawn over it.

/// An axis-aligned box in SVG pixels (y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Rect { x0, y0, x1, y1 }
    }

    /// A square of side `2 * half` around a point.
    pub fn around(x: f64, y: f64, half: f64) -> Self {
        Rect::new(x - half, y - half, x + half, y + half)
    }

    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    pub fn within(&self, o: &Rect) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }
}

/// Where text goes relative to its anchor point, as SVG's `text-anchor` says it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Anchor {
    Start,
    Middle,
    End,
}

impl Anchor {
    pub fn svg(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// A label's text position and the box it covers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Spot {
    pub x: f64,
    /// The baseline.
    pub y: f64,
    pub anchor: Anchor,
    pub rect: Rect,
}

/// Width of `text` at `size` px. No font metrics are at hand (the SVG names a generic
/// family), so this errs wide: DejaVu Sans, the widest common default, averages about 0.6 em.
pub(super) fn text_width(text: &str, size: f64, bold: bool) -> f64 {
    text.chars().count() as f64 * size * if bold { 0.68 } else { 0.62 }
}

/// The spot of `text` with its baseline at (`x`, `y`), padded by 2 px all round.
pub(super) fn spot(x: f64, y: f64, text: &str, size: f64, bold: bool, anchor: Anchor) -> Spot {
    let w = text_width(text, size, bold);
    let x0 = match anchor {
        Anchor::Start => x,
        Anchor::Middle => x - w / 2.0,
        Anchor::End => x - w,
    };
    Spot {
        x,
        y,
        anchor,
        rect: Rect::new(
            x0 - 2.0,
            y - size * 0.85 - 1.5,
            x0 + w + 2.0,
            y + size * 0.25 + 1.5,
        ),
    }
}

/// The boxes taken so far, inside the area labels may use.
pub(super) struct Placer {
    bounds: Rect,
    taken: Vec<Rect>,
}

impl Placer {
    pub fn new(bounds: Rect) -> Self {
        Placer {
            bounds,
            taken: Vec::new(),
        }
    }

    /// Keeps labels off something drawn that must stay readable (a base's square).
    pub fn block(&mut self, r: Rect) {
        self.taken.push(r);
    }

    /// The first candidate that fits the bounds and overlaps nothing taken; it is taken.
    pub fn place(&mut self, candidates: impl IntoIterator<Item = Spot>) -> Option<Spot> {
        let found = candidates.into_iter().find(|c| {
            c.rect.within(&self.bounds) && !self.taken.iter().any(|t| t.overlaps(&c.rect))
        })?;
        self.taken.push(found.rect);
        Some(found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_overlapping_label_takes_its_next_candidate_or_none() {
        let mut p = Placer::new(Rect::new(0.0, 0.0, 200.0, 100.0));
        let a = spot(10.0, 20.0, "P01", 12.0, true, Anchor::Start);
        assert_eq!(p.place([a]), Some(a));
        let b = spot(12.0, 22.0, "P02", 12.0, true, Anchor::Start);
        let c = spot(12.0, 60.0, "P02", 12.0, true, Anchor::Start);
        assert_eq!(p.place([b, c]), Some(c));
        assert_eq!(p.place([b]), None);
        // Outside the bounds is no place either.
        assert_eq!(
            p.place([spot(190.0, 50.0, "long", 12.0, false, Anchor::Start)]),
            None
        );
    }
}
