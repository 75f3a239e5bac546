//! Encoder counts ↔ screw angle, with the 32-bit wrap of the drive's counter undone.

use std::f64::consts::TAU;

/// Screw angle (rad) of an (unwrapped) encoder count.
pub fn counts_to_rad(counts: i64, counts_per_rev: u32) -> f64 {
    if counts_per_rev == 0 {
        return 0.0;
    }
    counts as f64 * TAU / f64::from(counts_per_rev)
}

/// Encoder count nearest to a screw angle (rad).
pub fn rad_to_counts(angle: f64, counts_per_rev: u32) -> i64 {
    (angle / TAU * f64::from(counts_per_rev)).round() as i64
}

/// Undoes the wrap of the drive's i32 position counter: each new raw reading is taken as
/// the previous one plus the shortest wrapping difference.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Unwrapper {
    last_raw: Option<i32>,
    total: i64,
}

impl Unwrapper {
    /// The unwrapped count of a raw reading.
    pub fn update(&mut self, raw: i32) -> i64 {
        match self.last_raw {
            None => self.total = i64::from(raw),
            Some(last) => self.total += i64::from(raw.wrapping_sub(last)),
        }
        self.last_raw = Some(raw);
        self.total
    }

    /// Forgets the history (after a reconnect the drive may have been power-cycled).
    pub fn reset(&mut self) {
        *self = Unwrapper::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_angles_round_trip() {
        assert_eq!(counts_to_rad(16_384, 16_384), TAU);
        assert!((counts_to_rad(-4096, 16_384) + TAU / 4.0).abs() < 1e-15);
        for angle in [-3.0, -0.001, 0.0, 0.5, 12.0] {
            let c = rad_to_counts(angle, 16_384);
            assert!((counts_to_rad(c, 16_384) - angle).abs() <= TAU / 16_384.0 / 2.0 + 1e-12);
        }
        assert_eq!(counts_to_rad(5, 0), 0.0);
    }

    #[test]
    fn the_counter_wrap_is_undone() {
        let mut u = Unwrapper::default();
        assert_eq!(u.update(i32::MAX - 1), i64::from(i32::MAX) - 1);
        assert_eq!(u.update(i32::MIN), i64::from(i32::MAX) + 1);
        assert_eq!(u.update(i32::MIN + 10), i64::from(i32::MAX) + 11);
        assert_eq!(u.update(i32::MAX), i64::from(i32::MAX));
        u.reset();
        assert_eq!(u.update(-5), -5);
    }
}
