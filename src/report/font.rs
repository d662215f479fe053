//! A tiny embedded bitmap font (5 × 8 cells) for overlay text, so rendering needs no system fonts.
//!
//! The glyphs are drawn below as a font sheet, six bands of sixteen characters in ASCII order from
//! space (32) to `~` (126). Each band is a header line naming its characters (each centred over its
//! glyph) and eight pixel rows; every glyph is five columns of `#` (ink) or `.` (paper) followed by
//! one space. Rows 0–6 hold capitals and digits; row 7 is only for descenders (g, j, p, q, y, comma).
//!
//! The sheet is parsed by a `const fn`, so a malformed sheet is a compile error, never a run-time
//! panic, and the parsed table costs nothing at run time.

use super::raster::{Canvas, Rgb};

/// Glyph cell size in font pixels.
pub(crate) const GLYPH_W: usize = 5;
pub(crate) const GLYPH_H: usize = 8;
/// Blank font pixels between glyphs and between lines.
const SPACING_X: usize = 1;
const SPACING_Y: usize = 2;

const FIRST: u8 = b' ';
const LAST: u8 = b'~';
const COUNT: usize = (LAST - FIRST + 1) as usize;
const PER_BAND: usize = 16;

const SHEET: &str = r#"
        !     "     #     $     %     &     '     (     )     *     +     ,     -     .     /
..... ..#.. .#.#. .#.#. ..#.. ##... .##.. ..#.. ...#. .#... ..... ..... ..... ..... ..... .....
..... ..#.. .#.#. .#.#. .#### ##..# #..#. ..#.. ..#.. ..#.. ..#.. ..#.. ..... ..... ..... ....#
..... ..#.. ..... ##### #.#.. ...#. #.#.. .#... .#... ...#. #.#.# ..#.. ..... ..... ..... ...#.
..... ..#.. ..... .#.#. .###. ..#.. .#... ..... .#... ...#. .###. ##### ..... ##### ..... ..#..
..... ..#.. ..... ##### ..#.# .#... #.#.# ..... .#... ...#. #.#.# ..#.. ..... ..... ..... .#...
..... ..... ..... .#.#. ####. #..## #..#. ..... ..#.. ..#.. ..#.. ..#.. .##.. ..... .##.. #....
..... ..#.. ..... .#.#. ..#.. ...## .##.# ..... ...#. .#... ..... ..... ..#.. ..... .##.. .....
..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .#... ..... ..... .....
  0     1     2     3     4     5     6     7     8     9     :     ;     <     =     >     ?
.###. ..#.. .###. ##### ...#. ##### ..##. ##### .###. .###. ..... ..... ...#. ..... .#... .###.
#...# .##.. #...# ...#. ..##. #.... .#... ....# #...# #...# .##.. .##.. ..#.. ..... ..#.. #...#
#..## ..#.. ....# ..#.. .#.#. ####. #.... ...#. #...# #...# .##.. .##.. .#... ##### ...#. ....#
#.#.# ..#.. ...#. ...#. #..#. ....# ####. ..#.. .###. .#### ..... ..... #.... ..... ....# ...#.
##..# ..#.. ..#.. ....# ##### ....# #...# .#... #...# ....# .##.. .##.. .#... ##### ...#. ..#..
#...# ..#.. .#... #...# ...#. #...# #...# .#... #...# ...#. .##.. ..#.. ..#.. ..... ..#.. .....
.###. .###. ##### .###. ...#. .###. .###. .#... .###. .##.. ..... .#... ...#. ..... .#... ..#..
..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .....
  @     A     B     C     D     E     F     G     H     I     J     K     L     M     N     O
.###. .###. ####. .###. ###.. ##### ##### .###. #...# .###. ..### #...# #.... #...# #...# .###.
#...# #...# #...# #...# #..#. #.... #.... #...# #...# ..#.. ...#. #..#. #.... ##.## #...# #...#
....# #...# #...# #.... #...# #.... #.... #.... #...# ..#.. ...#. #.#.. #.... #.#.# ##..# #...#
.##.# ##### ####. #.... #...# ####. ####. #.### ##### ..#.. ...#. ##... #.... #.#.# #.#.# #...#
#.#.# #...# #...# #.... #...# #.... #.... #...# #...# ..#.. ...#. #.#.. #.... #...# #..## #...#
#.#.# #...# #...# #...# #..#. #.... #.... #...# #...# ..#.. #..#. #..#. #.... #...# #...# #...#
.###. #...# ####. .###. ###.. ##### #.... .#### #...# .###. .##.. #...# ##### #...# #...# .###.
..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .....
  P     Q     R     S     T     U     V     W     X     Y     Z     [     \     ]     ^     _
####. .###. ####. .#### ##### #...# #...# #...# #...# #...# ##### .###. ..... .###. ..#.. .....
#...# #...# #...# #.... ..#.. #...# #...# #...# #...# #...# ....# .#... #.... ...#. .#.#. .....
#...# #...# #...# #.... ..#.. #...# #...# #...# .#.#. .#.#. ...#. .#... .#... ...#. #...# .....
####. #...# ####. .###. ..#.. #...# #...# #.#.# ..#.. ..#.. ..#.. .#... ..#.. ...#. ..... .....
#.... #.#.# #.#.. ....# ..#.. #...# #...# #.#.# .#.#. ..#.. .#... .#... ...#. ...#. ..... .....
#.... #..#. #..#. ....# ..#.. #...# .#.#. #.#.# #...# ..#.. #.... .#... ....# ...#. ..... .....
#.... .##.# #...# ####. ..#.. .###. ..#.. .#.#. #...# ..#.. ##### .###. ..... .###. ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... #####
  `     a     b     c     d     e     f     g     h     i     j     k     l     m     n     o
.#... ..... #.... ..... ....# ..... ..##. ..... #.... ..#.. ...#. #.... .##.. ..... ..... .....
..#.. ..... #.... ..... ....# ..... .#..# ..... #.... ..... ..... #.... ..#.. ..... ..... .....
..... .###. #.##. .###. .##.# .###. .#... .#### #.##. .##.. ..##. #..#. ..#.. ##.#. #.##. .###.
..... ....# ##..# #.... #..## #...# ###.. #...# ##..# ..#.. ...#. #.#.. ..#.. #.#.# ##..# #...#
..... .#### #...# #.... #...# ##### .#... #...# #...# ..#.. ...#. ##... ..#.. #.#.# #...# #...#
..... #...# #...# #...# #...# #.... .#... .#### #...# ..#.. ...#. #.#.. ..#.. #...# #...# #...#
..... .#### ####. .###. .#### .###. .#... ....# #...# .###. #..#. #..#. .###. #...# #...# .###.
..... ..... ..... ..... ..... ..... ..... .###. ..... ..... .##.. ..... ..... ..... ..... .....
  p     q     r     s     t     u     v     w     x     y     z     {     |     }     ~
..... ..... ..... ..... .#... ..... ..... ..... ..... ..... ..... ...## ..#.. ##... .....
..... ..... ..... ..... .#... ..... ..... ..... ..... ..... ..... ..#.. ..#.. ..#.. .....
####. .#### #.##. .#### ###.. #...# #...# #...# #...# #...# ##### ..#.. ..#.. ..#.. .#...
#...# #...# ##..# #.... .#... #...# #...# #...# .#.#. #...# ...#. .#... ..#.. ...#. #.#.#
#...# #...# #.... .###. .#... #...# #...# #.#.# ..#.. #...# ..#.. ..#.. ..#.. ..#.. ...#.
####. .#### #.... ....# .#..# #..## .#.#. #.#.# .#.#. .#### .#... ..#.. ..#.. ..#.. .....
#.... ....# #.... ####. ..##. .##.# ..#.. .#.#. #...# ....# ##### ...## ..#.. ##... .....
#.... ....# ..... ..... ..... ..... ..... ..... ..... .###. ..... ..... ..... ..... .....
"#;

/// Each glyph as eight row bitmasks, bit 4 the leftmost column; index = ASCII code − 32.
const FONT: [[u8; GLYPH_H]; COUNT] = parse_sheet(SHEET);

/// Parse the font sheet; panics here happen during compilation, pointing at a malformed sheet.
const fn parse_sheet(sheet: &str) -> [[u8; GLYPH_H]; COUNT] {
    let bytes = sheet.as_bytes();
    let mut font = [[0u8; GLYPH_H]; COUNT];
    let mut pos = 0; // byte offset of the current line's start
    let mut line = 0; // index among non-empty lines: band * 9 + (0 = header, 1..=8 = rows)
    while pos < bytes.len() {
        let mut end = pos;
        while end < bytes.len() && bytes[end] != b'\n' {
            end += 1;
        }
        if end > pos {
            let band = line / (GLYPH_H + 1);
            let row_in_band = line % (GLYPH_H + 1);
            let mut k = 0;
            while k < PER_BAND {
                let code = FIRST as usize + band * PER_BAND + k;
                if code <= LAST as usize {
                    let col = pos + k * (GLYPH_W + 1);
                    if row_in_band == 0 {
                        // The header names the glyph over its middle column.
                        let named = if col + 2 < end { bytes[col + 2] } else { b' ' };
                        if named as usize != code {
                            panic!("font sheet: header does not match the glyph order");
                        }
                    } else {
                        let mut bits = 0u8;
                        let mut c = 0;
                        while c < GLYPH_W {
                            if col + c >= end {
                                panic!("font sheet: pixel row too short");
                            }
                            bits <<= 1;
                            match bytes[col + c] {
                                b'#' => bits |= 1,
                                b'.' => {}
                                _ => panic!("font sheet: pixels must be '#' or '.'"),
                            }
                            c += 1;
                        }
                        font[code - FIRST as usize][row_in_band - 1] = bits;
                    }
                }
                k += 1;
            }
            line += 1;
        }
        pos = end + 1;
    }
    if line != COUNT.div_ceil(PER_BAND) * (GLYPH_H + 1) {
        panic!("font sheet: wrong number of lines");
    }
    font
}

/// The glyph for `ch`; characters outside printable ASCII draw as `?`.
fn glyph(ch: char) -> &'static [u8; GLYPH_H] {
    let code = if (FIRST as char..=LAST as char).contains(&ch) { ch as u8 } else { b'?' };
    &FONT[(code - FIRST) as usize]
}

/// Size in pixels of `text` drawn at `scale` (lines split at '\n'): (width, height).
pub(crate) fn text_size(text: &str, scale: usize) -> (usize, usize) {
    let lines = text.split('\n').count();
    let widest = text.split('\n').map(|l| l.chars().count()).max().unwrap_or(0);
    let w = (widest * (GLYPH_W + SPACING_X)).saturating_sub(SPACING_X);
    let h = (lines * (GLYPH_H + SPACING_Y)).saturating_sub(SPACING_Y);
    (w * scale, h * scale)
}

/// Draw `text` with its top-left corner at pixel (x, y), each font pixel a `scale` × `scale` square.
pub(crate) fn draw_text(canvas: &mut Canvas, x: i64, y: i64, text: &str, scale: usize, color: Rgb) {
    let s = scale as i64;
    for (li, line) in text.split('\n').enumerate() {
        let top = y + li as i64 * ((GLYPH_H + SPACING_Y) as i64 * s);
        for (ci, ch) in line.chars().enumerate() {
            let left = x + ci as i64 * ((GLYPH_W + SPACING_X) as i64 * s);
            for (row, bits) in glyph(ch).iter().enumerate() {
                for col in 0..GLYPH_W {
                    if bits & (1 << (GLYPH_W - 1 - col)) != 0 {
                        let (px, py) = (left + col as i64 * s, top + row as i64 * s);
                        canvas.fill_rect(px, py, px + s, py + s, color, 1.0);
                    }
                }
            }
        }
    }
}

/// Draw one line of `text` turned a quarter turn anticlockwise, reading upwards (a y-axis label):
/// (x, y) is the bottom-left corner of the turned text, which is `text_size(text).1` pixels wide
/// and `text_size(text).0` pixels tall.
pub(crate) fn draw_text_up(canvas: &mut Canvas, x: i64, y: i64, text: &str, scale: usize, color: Rgb) {
    let s = scale as i64;
    for (ci, ch) in text.chars().enumerate() {
        // The glyph's column u (rightwards in upright text) runs upwards; its row v runs rightwards.
        let start = ci as i64 * ((GLYPH_W + SPACING_X) as i64 * s);
        for (row, bits) in glyph(ch).iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (1 << (GLYPH_W - 1 - col)) != 0 {
                    let (u, v) = (start + col as i64 * s, row as i64 * s);
                    canvas.fill_rect(x + v, y - u - s, x + v + s, y - u, color, 1.0);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_printable_glyph_but_space_has_ink() {
        for code in (FIRST + 1)..=LAST {
            let g = glyph(code as char);
            assert!(g.iter().any(|&r| r != 0), "glyph {:?} is blank", code as char);
        }
        assert!(glyph(' ').iter().all(|&r| r == 0));
    }

    #[test]
    fn glyphs_are_distinct() {
        for a in FIRST..=LAST {
            for b in (a + 1)..=LAST {
                assert_ne!(glyph(a as char), glyph(b as char), "{:?} and {:?} look alike", a as char, b as char);
            }
        }
    }

    #[test]
    fn unknown_characters_fall_back_to_question_mark() {
        assert_eq!(glyph('é'), glyph('?'));
    }

    #[test]
    fn upward_text_is_the_upright_text_turned_a_quarter_turn() {
        let (w, h) = text_size("Ab", 1);
        let mut upright = Canvas::new(w, h, [0.0; 3]);
        draw_text(&mut upright, 0, 0, "Ab", 1, [1.0; 3]);
        let mut turned = Canvas::new(h, w, [0.0; 3]);
        draw_text_up(&mut turned, 0, w as i64, "Ab", 1, [1.0; 3]);
        let (a, b) = (upright.into_rgba(), turned.into_rgba());
        for y in 0..h {
            for x in 0..w {
                // Upright (x, y) lands at column y, row w − 1 − x.
                assert_eq!(a[(y * w + x) * 4], b[((w - 1 - x) * h + y) * 4], "pixel ({x}, {y})");
            }
        }
    }

    #[test]
    fn text_size_counts_lines_and_the_widest_line() {
        assert_eq!(text_size("ab\nabcd", 1), (4 * 6 - 1, 2 * 10 - 2));
        assert_eq!(text_size("", 2), (0, 16));
    }
}
