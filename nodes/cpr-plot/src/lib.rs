//! What the figure writers of `cpr-design` and `cpr-bag` share: plotters draws text only
//! with a registered TrueType font, and these machines may have none.

use plotters::style::FontStyle;
use std::sync::OnceLock;

/// Where Debian (`fonts-dejavu-core`, `fonts-liberation`) and other distributions put a
/// sans-serif font.
pub const FONT_PATHS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers "sans-serif" for plotters once per process, from the file named by the
/// environment variable `env_var` (the value `none` means: no text), else from
/// [`FONT_PATHS`]. Returns whether a font is registered; when none is, one warning line
/// prefixed with `program` says how to get one and figures are to be drawn without text.
pub fn font_available(env_var: &str, program: &str) -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let chosen = std::env::var(env_var).ok();
        if chosen.as_deref() == Some("none") {
            return false;
        }
        let mut candidates: Vec<String> = chosen.into_iter().collect();
        candidates.extend(FONT_PATHS.iter().map(|s| s.to_string()));
        for path in candidates {
            if let Ok(bytes) = std::fs::read(&path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok()
                {
                    return true;
                }
            }
        }
        eprintln!(
            "{program}: no TrueType font found (set {env_var} or install fonts-dejavu-core); figures are drawn without text"
        );
        false
    })
}
