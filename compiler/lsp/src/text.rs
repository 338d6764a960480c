//! Byte offsets ↔ LSP positions: lines split at `\n`, columns in UTF-16 code units (LSP's default
//! `positionEncoding`), so a span after `ç` or `→` lands where the editor draws it.

use lsp_types::{Position, Range};

/// Where the lines of one text start.
#[derive(Debug, Clone)]
pub struct LineIndex {
    line_starts: Vec<usize>,
    len: usize,
}

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        let line_starts = std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect();
        LineIndex { line_starts, len: text.len() }
    }

    /// The position of byte `offset` (clamped to the text; an offset inside a character counts from
    /// that character's start).
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let offset = offset.min(self.len);
        let line = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        };
        let start = self.line_starts.get(line).copied().unwrap_or(0);
        let mut end = offset;
        while end > start && !text.is_char_boundary(end) {
            end -= 1;
        }
        let column: usize = text.get(start..end).map_or(0, |s| s.chars().map(char::len_utf16).sum());
        Position::new(line as u32, column as u32)
    }

    pub fn range(&self, text: &str, start: usize, end: usize) -> Range {
        Range::new(self.position(text, start), self.position(text, end))
    }

    /// The byte offset of `pos`: a line past the end is the end of the text, a column past the end of
    /// its line is the line's end, a column inside a surrogate pair is the character's start.
    pub fn offset(&self, text: &str, pos: Position) -> usize {
        let Some(&start) = self.line_starts.get(pos.line as usize) else {
            return self.len;
        };
        let line_end = self.line_starts.get(pos.line as usize + 1).map_or(self.len, |n| n - 1);
        let line = text.get(start..line_end).unwrap_or("");
        let mut units = 0usize;
        for (i, c) in line.char_indices() {
            if units + c.len_utf16() > pos.character as usize {
                return start + i;
            }
            units += c.len_utf16();
        }
        line_end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_count_utf16_code_units() {
        // `é` is 2 bytes and 1 unit, `𝛼` 4 bytes and 2 units.
        let text = "ab\né𝛼x\n";
        let idx = LineIndex::new(text);
        assert_eq!(idx.position(text, 0), Position::new(0, 0));
        assert_eq!(idx.position(text, 3), Position::new(1, 0));
        assert_eq!(idx.position(text, 5), Position::new(1, 1));
        assert_eq!(idx.position(text, 9), Position::new(1, 3), "after the astral character");
        assert_eq!(idx.position(text, 7), Position::new(1, 1), "inside a character: its start");
        assert_eq!(idx.offset(text, Position::new(1, 3)), 9);
        assert_eq!(idx.offset(text, Position::new(1, 2)), 5, "inside the surrogate pair");
        assert_eq!(idx.offset(text, Position::new(1, 99)), 10, "past the line's end");
        assert_eq!(idx.offset(text, Position::new(99, 0)), text.len(), "past the last line");
        assert_eq!(idx.position(text, 999), Position::new(2, 0));
    }
}
