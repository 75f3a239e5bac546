//! The command-line convention every program of the project follows (ARCHITECTURE.md §7):
//! bad input is one line on stderr naming what was wrong, and exit code 2.

/// Exit code for bad input (arguments, files, parameters).
pub const EXIT_BAD_INPUT: u8 = 2;

/// A command-line parser's error as one line: clap renders a message, a blank line, a usage
/// block and a hint; this keeps the message lines before the usage, joined by spaces, without
/// the leading `error: `.
pub fn usage_error_line(rendered: &str) -> String {
    let line = rendered
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    line.strip_prefix("error: ").unwrap_or(&line).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clap_error_becomes_its_message_on_one_line() {
        let rendered = "error: invalid value 'x' for '--duration <S>': invalid float literal\n\
                        \n\
                        Usage: cpr-sim run --duration <S>\n\
                        \n\
                        For more information, try '--help'.\n";
        assert_eq!(
            usage_error_line(rendered),
            "invalid value 'x' for '--duration <S>': invalid float literal"
        );
    }

    #[test]
    fn a_message_over_several_lines_is_joined() {
        let rendered = "error: the following required arguments were not provided:\n  --link <PATH>\n\nUsage: dct0040-sim --link <PATH>\n";
        assert_eq!(
            usage_error_line(rendered),
            "the following required arguments were not provided: --link <PATH>"
        );
    }
}
