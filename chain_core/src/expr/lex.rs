//! The lexer: an expression's text split into tokens, with the 1-based column of each.

#[derive(Debug, Clone, PartialEq)]
pub(super) enum TokKind {
    Num(f64),
    Ident(String),
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    End,
    /// A lexical error; always the last token.
    Bad(String),
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Tok {
    pub(super) kind: TokKind,
    /// 1-based column in characters.
    pub(super) col: usize,
    pub(super) text: String,
}

impl Tok {
    pub(super) fn describe(&self) -> String {
        match self.kind {
            TokKind::Num(_) => format!("number '{}'", self.text),
            TokKind::Ident(_) => format!("identifier '{}'", self.text),
            TokKind::End => "end of input".to_string(),
            _ => format!("'{}'", self.text),
        }
    }
}

/// Splits `src` into tokens; the list ends with `End` or with a `Bad` token at the
/// first lexical error.
pub(super) fn lex(src: &str) -> Vec<Tok> {
    let chars: Vec<char> = src.chars().collect();
    let len = chars.len();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < len {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let tok = if let Some(kind) = operator(c) {
            i += 1;
            Tok {
                kind,
                col,
                text: c.to_string(),
            }
        } else if c.is_ascii_digit() || c == '.' {
            number(&chars, &mut i)
        } else if c.is_ascii_alphabetic() || c == '_' {
            identifier(&chars, &mut i)
        } else {
            bad(col, format!("unexpected character {c:?}"))
        };
        let stop = matches!(tok.kind, TokKind::Bad(_));
        toks.push(tok);
        if stop {
            return toks;
        }
    }
    toks.push(Tok {
        kind: TokKind::End,
        col: len + 1,
        text: String::new(),
    });
    toks
}

/// The token of a one-character operator or parenthesis.
fn operator(c: char) -> Option<TokKind> {
    Some(match c {
        '+' => TokKind::Plus,
        '-' => TokKind::Minus,
        '*' => TokKind::Star,
        '/' => TokKind::Slash,
        '^' => TokKind::Caret,
        '(' => TokKind::LParen,
        ')' => TokKind::RParen,
        _ => return None,
    })
}

/// A lexical error at column `col`.
fn bad(col: usize, message: String) -> Tok {
    Tok {
        kind: TokKind::Bad(message),
        col,
        text: String::new(),
    }
}

/// The number that starts at `*i` (digits, an optional fraction, an optional exponent),
/// with `*i` moved past it; a `Bad` token if it is malformed or not finite.
fn number(chars: &[char], i: &mut usize) -> Tok {
    let len = chars.len();
    let start = *i;
    let col = start + 1;
    let text = |a: usize, b: usize| chars[a..b].iter().collect::<String>();
    let digits_from = |mut k: usize| {
        while k < len && chars[k].is_ascii_digit() {
            k += 1;
        }
        k
    };
    *i = digits_from(*i);
    let mut digits = *i - start;
    if *i < len && chars[*i] == '.' {
        let frac = *i + 1;
        *i = digits_from(frac);
        digits += *i - frac;
    }
    if digits == 0 {
        return bad(col, "malformed number '.'".to_string());
    }
    if *i < len && (chars[*i] == 'e' || chars[*i] == 'E') {
        let mut j = *i + 1;
        if j < len && (chars[j] == '+' || chars[j] == '-') {
            j += 1;
        }
        if !(j < len && chars[j].is_ascii_digit()) {
            let t = text(start, j);
            return bad(
                col,
                format!("malformed number '{t}': the exponent needs digits"),
            );
        }
        *i = digits_from(j);
    }
    let t = text(start, *i);
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Tok {
            kind: TokKind::Num(v),
            col,
            text: t,
        },
        Ok(_) => bad(col, format!("number '{t}' is out of range")),
        Err(_) => bad(col, format!("malformed number '{t}'")),
    }
}

/// The identifier that starts at `*i`, with `*i` moved past it.
fn identifier(chars: &[char], i: &mut usize) -> Tok {
    let start = *i;
    while *i < chars.len() && (chars[*i].is_ascii_alphanumeric() || chars[*i] == '_') {
        *i += 1;
    }
    let t: String = chars[start..*i].iter().collect();
    Tok {
        kind: TokKind::Ident(t.clone()),
        col: start + 1,
        text: t,
    }
}
