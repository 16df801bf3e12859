//! What the binary prints is made safe for a terminal here: every line of stdout and stderr that
//! can quote input (file names, method and sequence names, frame ids) goes through [`shown`].

/// `s` with every control character but the line break (`\n`) written as a `\u{…}` escape, and
/// so are the invisible characters that can disguise text (zero-width spaces, direction marks, a
/// BOM): an ESC (`\u{1b}`) from a sequence name cannot start a terminal escape sequence, a CR
/// cannot overwrite the line, a BEL cannot ring. A message's own line breaks stay (the GPU
/// report spans lines); a tab stays too.
pub(crate) fn shown(s: &str) -> String {
    let unsafe_char = |c: char| {
        (c.is_control() && c != '\n' && c != '\t')
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2060}'..='\u{2069}' | '\u{feff}')
    };
    if !s.chars().any(unsafe_char) {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 16);
    for c in s.chars() {
        if unsafe_char(c) {
            out.push_str(&format!("\\u{{{:04x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::shown;

    #[test]
    fn terminal_controls_are_escaped() {
        let hostile = "seq\u{1b}]0;PWNED\u{7}\u{1b}[2J\r\u{9b}31m\u{202e}x";
        let s = shown(hostile);
        assert_eq!(s, "seq\\u{001b}]0;PWNED\\u{0007}\\u{001b}[2J\\u{000d}\\u{009b}31m\\u{202e}x");
        assert!(!s.chars().any(|c| c.is_control()));
        // Line breaks and tabs of the message itself stay; plain text is unchanged.
        assert_eq!(shown("a\tb\nc"), "a\tb\nc");
        assert_eq!(shown("Δt 0.5 m"), "Δt 0.5 m");
        // Negative control: the raw text does hold the escape.
        assert!(hostile.contains('\u{1b}'));
    }
}
