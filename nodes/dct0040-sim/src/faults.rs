//! Fault injection on the serial line, from the command line (`--fault`) and at run time
//! (`fault ...` on the control socket), and the deterministic random source behind it.
//!
//! Spec: comma-separated `KEY=VALUE` items (`--fault` may be repeated):
//!
//! | item | effect |
//! | --- | --- |
//! | `drop=P` | each byte the drive sends is lost with probability P |
//! | `corrupt=P` | each byte the drive sends has one random bit flipped with probability P |
//! | `rx-drop=P`, `rx-corrupt=P` | the same for the bytes the drive receives |
//! | `latency=DUR` | added to every reply (after the wire time) |
//! | `stall=T` | from time T on the drive ignores the line (no replies, requests not executed) |
//! | `stall-for=DUR@T` | the same for DUR from T |
//! | `disconnect=DUR@T` | at T the pty is closed and the link removed; after DUR both come back |
//!
//! DUR and T: a number with a unit `us`, `ms` or `s` (`300ms`, `1.5s`). `@T` may be left
//! out (T = 0). On the command line T counts from the start of the simulation; on the
//! control socket it counts from the moment the command arrives. All times are simulated
//! time (see `--speed`). While stalled or disconnected the plant and the watchdog go on.

/// Parses `250us`, `2ms`, `1.5s` into seconds.
pub fn parse_duration(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let (number, scale) = if let Some(n) = t.strip_suffix("us") {
        (n, 1e-6)
    } else if let Some(n) = t.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1.0)
    } else {
        return Err(format!("`{t}` has no unit (write e.g. 300ms, 5s or 250us)"));
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v * scale),
        _ => Err(format!("`{t}` is not a duration >= 0 (e.g. 300ms, 5s)")),
    }
}

fn parse_probability(key: &str, text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("{key}={text}: must be a fraction in 0..=1")),
    }
}

/// `DUR@T` or `DUR` → (DUR, T).
fn parse_window(key: &str, text: &str) -> Result<(f64, f64), String> {
    let (dur, at) = match text.split_once('@') {
        Some((d, a)) => (d, Some(a)),
        None => (text, None),
    };
    let dur = parse_duration(dur).map_err(|e| format!("{key}: {e}"))?;
    let at = match at {
        Some(a) => parse_duration(a).map_err(|e| format!("{key}: {e}"))?,
        None => 0.0,
    };
    Ok((dur, at))
}

/// A time window [start, end) in simulated seconds; `end = None` is open-ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Start, s.
    pub start_s: f64,
    /// End, s (None: forever).
    pub end_s: Option<f64>,
}

impl Window {
    /// Whether `t` lies in the window.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start_s
            && match self.end_s {
                Some(e) => t < e,
                None => true,
            }
    }
}

/// The faults in force on the line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineFaults {
    /// P(drop) per transmitted byte.
    pub tx_drop: f64,
    /// P(bit flip) per transmitted byte.
    pub tx_corrupt: f64,
    /// P(drop) per received byte.
    pub rx_drop: f64,
    /// P(bit flip) per received byte.
    pub rx_corrupt: f64,
    /// Extra reply latency, s.
    pub latency_s: f64,
    /// Stall windows.
    pub stalls: Vec<Window>,
    /// Disconnect windows (closed pty, no link).
    pub disconnects: Vec<Window>,
}

impl LineFaults {
    /// Parses a spec with times counted from 0.
    pub fn parse(spec: &str) -> Result<Self, String> {
        let mut f = LineFaults::default();
        f.merge(spec, 0.0)?;
        Ok(f)
    }

    /// Applies the items of `spec`; times `@T` are offset by `now_s`. `clear` resets all.
    pub fn merge(&mut self, spec: &str, now_s: f64) -> Result<(), String> {
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            if item == "clear" {
                *self = LineFaults::default();
                continue;
            }
            let Some((key, value)) = item.split_once('=') else {
                return Err(format!("fault `{item}` is not KEY=VALUE (or `clear`)"));
            };
            let key = key.trim();
            match key {
                "drop" => self.tx_drop = parse_probability(key, value)?,
                "corrupt" => self.tx_corrupt = parse_probability(key, value)?,
                "rx-drop" => self.rx_drop = parse_probability(key, value)?,
                "rx-corrupt" => self.rx_corrupt = parse_probability(key, value)?,
                "latency" => {
                    self.latency_s = parse_duration(value).map_err(|e| format!("latency: {e}"))?
                }
                "stall" => {
                    let at = parse_duration(value).map_err(|e| format!("stall: {e}"))?;
                    self.stalls.push(Window {
                        start_s: now_s + at,
                        end_s: None,
                    });
                }
                "stall-for" => {
                    let (dur, at) = parse_window(key, value)?;
                    self.stalls.push(Window {
                        start_s: now_s + at,
                        end_s: Some(now_s + at + dur),
                    });
                }
                "disconnect" => {
                    let (dur, at) = parse_window(key, value)?;
                    self.disconnects.push(Window {
                        start_s: now_s + at,
                        end_s: Some(now_s + at + dur),
                    });
                }
                other => {
                    return Err(format!(
                        "unknown fault `{other}` (drop, corrupt, rx-drop, rx-corrupt, latency, \
                         stall, stall-for, disconnect, clear)"
                    ))
                }
            }
        }
        Ok(())
    }

    /// Whether the drive is stalled at `t`.
    pub fn stalled(&self, t: f64) -> bool {
        self.stalls.iter().any(|w| w.contains(t))
    }

    /// The disconnect window containing `t`, if any.
    pub fn disconnected(&self, t: f64) -> Option<Window> {
        self.disconnects.iter().copied().find(|w| w.contains(t))
    }
}

/// SplitMix64: small, fast, deterministic for a given seed.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// True with probability p (never draws for p = 0, so a clean line uses no numbers).
    pub fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.uniform() < p
    }

    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            0
        } else {
            self.next_u64() % n
        }
    }
}

/// Counts of what the fault injection did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InjectionCounters {
    /// Transmitted bytes dropped.
    pub tx_dropped: u64,
    /// Transmitted bytes corrupted.
    pub tx_corrupted: u64,
    /// Received bytes dropped.
    pub rx_dropped: u64,
    /// Received bytes corrupted.
    pub rx_corrupted: u64,
    /// Requests ignored because the drive was stalled.
    pub stalled_requests: u64,
    /// Disconnects performed.
    pub disconnects: u64,
}

/// Applies drop/corrupt with probabilities to `bytes`, returning what goes on.
pub fn mangle(
    bytes: &[u8],
    drop: f64,
    corrupt: f64,
    rng: &mut Rng,
    dropped: &mut u64,
    corrupted: &mut u64,
) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes.len());
    for &b in bytes {
        if rng.chance(drop) {
            *dropped += 1;
            continue;
        }
        if rng.chance(corrupt) {
            *corrupted += 1;
            out.push(b ^ (1u8 << rng.below(8)));
        } else {
            out.push(b);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_issue_examples() {
        let f = LineFaults::parse(
            "drop=0.01,corrupt=0.001,latency=2ms,stall-for=300ms@5s,disconnect=500ms@3s",
        )
        .unwrap();
        assert_eq!(f.tx_drop, 0.01);
        assert_eq!(f.tx_corrupt, 0.001);
        assert!((f.latency_s - 2e-3).abs() < 1e-15);
        assert!(!f.stalled(4.9) && f.stalled(5.1) && !f.stalled(5.31));
        assert!(f.disconnected(3.2).is_some() && f.disconnected(3.6).is_none());
        let s = LineFaults::parse("stall=5s").unwrap();
        assert!(!s.stalled(4.0) && s.stalled(1e6));
        let mut r = LineFaults::default();
        r.merge("disconnect=500ms", 10.0).unwrap();
        assert!(r.disconnected(10.1).is_some());
        r.merge("clear", 0.0).unwrap();
        assert_eq!(r, LineFaults::default());
    }

    #[test]
    fn rejects_bad_specs() {
        for bad in [
            "drop=2",
            "drop=x",
            "latency=5",
            "stall-for=1s@x",
            "nonsense=1",
            "drop",
            "latency=-1ms",
        ] {
            assert!(LineFaults::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn rng_is_deterministic_and_fair() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let n = 100_000;
        let mut hits = 0;
        for _ in 0..n {
            assert_eq!(a.next_u64(), b.next_u64());
            if a.chance(0.1) {
                hits += 1;
            }
            b.chance(0.1);
        }
        assert!((hits as f64 / n as f64 - 0.1).abs() < 0.005);
    }
}
