//! A positioned view of a RON document: where each value sits in the source.
//!
//! serde tells us *that* a scenario is wrong; this module tells us *where*.
//! It parses the RON syntax (not the schema) into a light tree of byte spans so
//! that a validation error can name `file:line:col`, a byte position can be
//! turned back into a field path (`bodies[0].centre`), and a `--set PATH=VALUE`
//! override can be applied to the text itself — the resolved scenario keeps the
//! author's comments and layout.

use std::fmt;

/// One step of a field path: a struct field or a sequence index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    Key(String),
    Index(usize),
}

/// A field path such as `bodies[0].swelling_ratio`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FieldPath(pub Vec<Seg>);

impl FieldPath {
    /// Parses `a.b[2].c`. Errors name what was wrong with the path text.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut segs = Vec::new();
        let mut rest = text.trim();
        if rest.is_empty() {
            return Err("empty path".into());
        }
        let mut expect_key = true;
        while !rest.is_empty() {
            if let Some(r) = rest.strip_prefix('[') {
                let close = r
                    .find(']')
                    .ok_or_else(|| format!("unclosed `[` in `{text}`"))?;
                let idx: usize = r[..close]
                    .trim()
                    .parse()
                    .map_err(|_| format!("`{}` is not an index in `{text}`", &r[..close]))?;
                segs.push(Seg::Index(idx));
                rest = &r[close + 1..];
                expect_key = false;
                continue;
            }
            if let Some(r) = rest.strip_prefix('.') {
                if expect_key {
                    return Err(format!("unexpected `.` in `{text}`"));
                }
                rest = r;
                expect_key = true;
                continue;
            }
            if !expect_key {
                return Err(format!("expected `.` or `[` in `{text}`"));
            }
            let end = rest.find(['.', '[']).unwrap_or(rest.len());
            let key = &rest[..end];
            if !is_ident(key) {
                return Err(format!("`{key}` is not a field name in `{text}`"));
            }
            segs.push(Seg::Key(key.to_string()));
            rest = &rest[end..];
            expect_key = false;
        }
        if expect_key {
            return Err(format!("path `{text}` ends with `.`"));
        }
        Ok(FieldPath(segs))
    }

    pub fn key(mut self, k: &str) -> Self {
        self.0.push(Seg::Key(k.to_string()));
        self
    }

    pub fn index(mut self, i: usize) -> Self {
        self.0.push(Seg::Index(i));
        self
    }

    pub fn is_prefix_of(&self, other: &FieldPath) -> bool {
        other.0.len() >= self.0.len() && other.0[..self.0.len()] == self.0[..]
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Seg::Key(k) if i == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

/// A value in the document, with its byte span `[start, end)`.
#[derive(Clone, Debug)]
pub struct Node {
    pub start: usize,
    pub end: usize,
    pub kind: Kind,
}

#[derive(Clone, Debug)]
pub enum Kind {
    /// `(a: 1, b: 2)` or `Name(a: 1)`; `close` is the offset of `)`.
    Struct {
        name: Option<String>,
        fields: Vec<Field>,
        close: usize,
        trailing_comma: bool,
    },
    /// `(1, 2)`, `Some(x)`, `Name(x)`.
    Tuple {
        name: Option<String>,
        items: Vec<Node>,
    },
    /// `[a, b]`
    Seq { items: Vec<Node> },
    /// `{k: v}`
    Map { entries: Vec<(Node, Node)> },
    /// number, string, char, bool or a bare identifier (unit variant)
    Atom,
}

#[derive(Clone, Debug)]
pub struct Field {
    pub key: String,
    pub key_start: usize,
    pub value: Node,
}

impl Node {
    /// The struct name (`Cell` in `Cell(...)`), if any.
    pub fn name(&self) -> Option<&str> {
        match &self.kind {
            Kind::Struct { name, .. } | Kind::Tuple { name, .. } => name.as_deref(),
            _ => None,
        }
    }

    /// The child at one path step (struct fields, list items). Named one-element tuples (`Some(x)`, a
    /// newtype variant) are looked through for keys.
    pub fn child(&self, seg: &Seg) -> Option<&Node> {
        match (&self.kind, seg) {
            (Kind::Struct { fields, .. }, Seg::Key(k)) => {
                fields.iter().find(|f| &f.key == k).map(|f| &f.value)
            }
            (Kind::Tuple { items, .. }, Seg::Key(_)) if items.len() == 1 => items[0].child(seg),
            (Kind::Seq { items }, Seg::Index(i)) | (Kind::Tuple { items, .. }, Seg::Index(i)) => {
                items.get(*i)
            }
            // map keys need the source text: see `Doc::child`
            _ => None,
        }
    }

    fn unwrap_newtype(&self) -> &Node {
        match &self.kind {
            Kind::Tuple { items, .. } if items.len() == 1 => items[0].unwrap_newtype(),
            _ => self,
        }
    }
}

/// A parsed document: the source and its tree.
#[derive(Clone, Debug)]
pub struct Doc {
    pub src: String,
    pub root: Node,
}

/// A syntax error found while building the tree (ron reports the same ones
/// with better words; this is only used when ron itself accepted the text).
#[derive(Debug)]
pub struct SyntaxError {
    pub offset: usize,
    pub message: String,
    /// Whether the text is nested deeper than [`MAX_DEPTH`].
    pub too_deep: bool,
}

impl Doc {
    pub fn parse(src: &str) -> Result<Doc, SyntaxError> {
        let mut p = Parser {
            s: src.as_bytes(),
            i: 0,
            depth: 0,
        };
        p.skip_ws();
        // `#![enable(...)]` attributes
        while p.peek() == Some(b'#') {
            while let Some(c) = p.peek() {
                p.i += 1;
                if c == b']' {
                    break;
                }
            }
            p.skip_ws();
        }
        let root = p.value()?;
        p.skip_ws();
        if p.i < p.s.len() {
            return Err(p.err("unexpected text after the scenario"));
        }
        Ok(Doc {
            src: src.to_string(),
            root,
        })
    }

    /// The node at `path`, if present.
    pub fn find(&self, path: &FieldPath) -> Option<&Node> {
        let mut n = &self.root;
        for seg in &path.0 {
            n = self.child(n, seg)?;
        }
        Some(n)
    }

    fn child<'a>(&self, n: &'a Node, seg: &Seg) -> Option<&'a Node> {
        if let (Kind::Map { entries }, Seg::Key(k)) = (&n.kind, seg) {
            return entries
                .iter()
                .find(|(key, _)| self.atom_text(key) == *k)
                .map(|(_, v)| v);
        }
        n.child(seg)
    }

    /// The text of an atom with string quotes removed.
    pub fn atom_text(&self, n: &Node) -> String {
        let t = &self.src[n.start..n.end];
        t.strip_prefix('"')
            .and_then(|t| t.strip_suffix('"'))
            .unwrap_or(t)
            .to_string()
    }

    /// Where `path` (or its longest present prefix) starts: 1-based line and column.
    pub fn position_of(&self, path: &FieldPath) -> (usize, usize) {
        let mut n = &self.root;
        let mut at = n.start;
        for seg in &path.0 {
            match self.child(n, seg) {
                Some(c) => {
                    n = c;
                    at = c.start;
                }
                None => break,
            }
        }
        line_col(&self.src, at)
    }

    /// The field path of the innermost value containing byte `offset`.
    pub fn path_at(&self, offset: usize) -> FieldPath {
        let mut path = FieldPath::default();
        let mut n = &self.root;
        'down: loop {
            match &n.kind {
                Kind::Struct { fields, .. } => {
                    for f in fields {
                        if offset >= f.key_start && offset <= f.value.end {
                            path.0.push(Seg::Key(f.key.clone()));
                            n = &f.value;
                            continue 'down;
                        }
                    }
                }
                Kind::Tuple { items, .. } if items.len() == 1 => {
                    if offset >= items[0].start && offset <= items[0].end {
                        n = &items[0];
                        continue 'down;
                    }
                }
                Kind::Seq { items } | Kind::Tuple { items, .. } => {
                    for (i, it) in items.iter().enumerate() {
                        if offset >= it.start && offset <= it.end {
                            path.0.push(Seg::Index(i));
                            n = it;
                            continue 'down;
                        }
                    }
                }
                Kind::Map { entries } => {
                    for (k, v) in entries {
                        if offset >= k.start && offset <= v.end {
                            path.0.push(Seg::Key(self.atom_text(k)));
                            n = v;
                            continue 'down;
                        }
                    }
                }
                Kind::Atom => {}
            }
            break;
        }
        path
    }

    /// Returns the text with the value at `path` replaced by `value` (or the
    /// missing field inserted into its struct). Errors say why the path cannot
    /// be set.
    pub fn with_value(&self, path: &FieldPath, value: &str) -> Result<String, String> {
        let mut n = &self.root;
        for (depth, seg) in path.0.iter().enumerate() {
            if let Some(c) = self.child(n, seg) {
                n = c;
                continue;
            }
            let here = FieldPath(path.0[..depth].to_vec());
            let inner = n.unwrap_newtype();
            return match (seg, &inner.kind) {
                (
                    Seg::Key(_),
                    Kind::Struct {
                        fields,
                        close,
                        trailing_comma,
                        ..
                    },
                ) => {
                    // Insert the rest of the path as nested anonymous structs.
                    let mut text = String::new();
                    let rest = &path.0[depth..];
                    for (i, s) in rest.iter().enumerate() {
                        match s {
                            Seg::Key(k) if i + 1 == rest.len() => text += &format!("{k}: {value}"),
                            Seg::Key(k) => text += &format!("{k}: ("),
                            Seg::Index(_) => {
                                return Err(format!(
                                    "`{}` is not in the file, so it cannot be indexed",
                                    FieldPath(path.0[..depth + i].to_vec())
                                ));
                            }
                        }
                    }
                    text += &")".repeat(rest.len() - 1);
                    let sep = if fields.is_empty() || *trailing_comma {
                        ""
                    } else {
                        ", "
                    };
                    let mut out = self.src.clone();
                    out.insert_str(*close, &format!("{sep}{text}"));
                    Ok(out)
                }
                (Seg::Index(i), Kind::Seq { items }) => Err(format!(
                    "`{here}` has {} entries, there is no index {i}",
                    items.len()
                )),
                (Seg::Index(_), _) => Err(format!("`{here}` is not a list")),
                (Seg::Key(k), _) => Err(format!(
                    "`{}` has no field `{k}` (it is not a struct)",
                    if here.0.is_empty() {
                        "scenario".to_string()
                    } else {
                        here.to_string()
                    }
                )),
            };
        }
        let mut out = self.src.clone();
        out.replace_range(n.start..n.end, value);
        Ok(out)
    }
}

/// 1-based line and character column of a byte offset (ron's convention).
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte offset of a 1-based line and character column.
pub fn offset_of(src: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in src.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            return off
                + l.char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(l.len(), |(b, _)| b);
        }
        off += l.len();
    }
    src.len()
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    /// How many values the one being parsed is inside.
    depth: usize,
}

/// The deepest a value may be nested (a scenario needs under ten levels):
/// the parsers recurse, and a file nested tens of thousands deep would
/// overflow the stack instead of giving an error.
pub const MAX_DEPTH: usize = 64;

impl Parser<'_> {
    fn err(&self, m: &str) -> SyntaxError {
        SyntaxError {
            offset: self.i,
            message: m.to_string(),
            too_deep: false,
        }
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn skip_ws(&mut self) {
        loop {
            match self.peek() {
                Some(c) if c.is_ascii_whitespace() => self.i += 1,
                Some(b'/') if self.s.get(self.i + 1) == Some(&b'/') => {
                    while let Some(c) = self.peek() {
                        if c == b'\n' {
                            break;
                        }
                        self.i += 1;
                    }
                }
                Some(b'/') if self.s.get(self.i + 1) == Some(&b'*') => {
                    self.i += 2;
                    let mut depth = 1;
                    while depth > 0 && self.i < self.s.len() {
                        if self.s[self.i..].starts_with(b"/*") {
                            depth += 1;
                            self.i += 2;
                        } else if self.s[self.i..].starts_with(b"*/") {
                            depth -= 1;
                            self.i += 2;
                        } else {
                            self.i += 1;
                        }
                    }
                }
                _ => return,
            }
        }
    }

    fn ident(&mut self) -> Option<String> {
        let start = self.i;
        // raw identifiers r#name
        if self.s[self.i..].starts_with(b"r#") && !self.s[self.i..].starts_with(b"r#\"") {
            self.i += 2;
        }
        while let Some(c) = self.peek() {
            if c.is_ascii_alphanumeric() || c == b'_' {
                self.i += 1;
            } else {
                break;
            }
        }
        (self.i > start).then(|| {
            String::from_utf8_lossy(&self.s[start..self.i])
                .trim_start_matches("r#")
                .to_string()
        })
    }

    /// One value, at most [`MAX_DEPTH`] levels deep.
    fn value(&mut self) -> Result<Node, SyntaxError> {
        self.skip_ws();
        if self.depth >= MAX_DEPTH {
            return Err(SyntaxError {
                too_deep: true,
                ..self.err(&format!("nested deeper than {MAX_DEPTH} levels"))
            });
        }
        self.depth += 1;
        let v = self.one_value();
        self.depth -= 1;
        v
    }

    fn one_value(&mut self) -> Result<Node, SyntaxError> {
        let start = self.i;
        match self.peek() {
            None => Err(self.err("unexpected end of file")),
            Some(b'(') => self.parens(start, None),
            Some(b'[') => {
                self.i += 1;
                let items = self.list(b']')?;
                Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Seq { items },
                })
            }
            Some(b'{') => {
                self.i += 1;
                let mut entries = Vec::new();
                loop {
                    self.skip_ws();
                    if self.peek() == Some(b'}') {
                        self.i += 1;
                        break;
                    }
                    let k = self.value()?;
                    self.skip_ws();
                    if self.peek() != Some(b':') {
                        return Err(self.err("expected `:` in map"));
                    }
                    self.i += 1;
                    let v = self.value()?;
                    entries.push((k, v));
                    self.skip_ws();
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {}
                        _ => return Err(self.err("expected `,` or `}`")),
                    }
                }
                Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Map { entries },
                })
            }
            Some(b'"') => {
                self.string()?;
                Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Atom,
                })
            }
            Some(b'r')
                if self.s[self.i..].starts_with(b"r#\"")
                    || self.s[self.i..].starts_with(b"r\"") =>
            {
                self.i += 1;
                let mut hashes = 0;
                while self.peek() == Some(b'#') {
                    hashes += 1;
                    self.i += 1;
                }
                self.i += 1;
                let mut close = vec![b'"'];
                close.extend(std::iter::repeat_n(b'#', hashes));
                while self.i < self.s.len() && !self.s[self.i..].starts_with(&close) {
                    self.i += 1;
                }
                self.i = (self.i + close.len()).min(self.s.len());
                Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Atom,
                })
            }
            Some(b'\'') => {
                self.i += 1;
                while let Some(c) = self.peek() {
                    self.i += 1;
                    if c == b'\\' {
                        self.i += 1;
                    } else if c == b'\'' {
                        break;
                    }
                }
                Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Atom,
                })
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let name = self.ident().unwrap_or_default();
                let after = self.i;
                self.skip_ws();
                if self.peek() == Some(b'(') {
                    self.parens(start, Some(name))
                } else {
                    self.i = after;
                    Ok(Node {
                        start,
                        end: after,
                        kind: Kind::Atom,
                    })
                }
            }
            Some(c) if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' => {
                self.i += 1;
                while let Some(c) = self.peek() {
                    let prev = self.s[self.i - 1];
                    let exp_sign = (c == b'-' || c == b'+') && (prev == b'e' || prev == b'E');
                    if c.is_ascii_alphanumeric() || c == b'.' || c == b'_' || exp_sign {
                        self.i += 1;
                    } else {
                        break;
                    }
                }
                Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Atom,
                })
            }
            Some(_) => Err(self.err("unexpected character")),
        }
    }

    fn string(&mut self) -> Result<(), SyntaxError> {
        self.i += 1;
        while let Some(c) = self.peek() {
            self.i += 1;
            match c {
                b'\\' => self.i += 1,
                b'"' => return Ok(()),
                _ => {}
            }
        }
        Err(self.err("unterminated string"))
    }

    /// `( ... )`: a struct if it starts with `ident :`, else a tuple.
    fn parens(&mut self, start: usize, name: Option<String>) -> Result<Node, SyntaxError> {
        self.i += 1; // (
        self.skip_ws();
        let save = self.i;
        let is_struct = match self.ident() {
            Some(_) => {
                self.skip_ws();
                let colon = self.peek() == Some(b':');
                self.i = save;
                colon
            }
            None => self.peek() == Some(b')'),
        };
        if !is_struct {
            let items = self.list(b')')?;
            return Ok(Node {
                start,
                end: self.i,
                kind: Kind::Tuple { name, items },
            });
        }
        let mut fields = Vec::new();
        let mut trailing_comma = false;
        loop {
            self.skip_ws();
            if self.peek() == Some(b')') {
                let close = self.i;
                self.i += 1;
                return Ok(Node {
                    start,
                    end: self.i,
                    kind: Kind::Struct {
                        name,
                        fields,
                        close,
                        trailing_comma,
                    },
                });
            }
            let key_start = self.i;
            let key = self
                .ident()
                .ok_or_else(|| self.err("expected a field name"))?;
            self.skip_ws();
            if self.peek() != Some(b':') {
                return Err(self.err("expected `:` after a field name"));
            }
            self.i += 1;
            let value = self.value()?;
            fields.push(Field {
                key,
                key_start,
                value,
            });
            self.skip_ws();
            trailing_comma = false;
            match self.peek() {
                Some(b',') => {
                    self.i += 1;
                    trailing_comma = true;
                }
                Some(b')') => {}
                _ => return Err(self.err("expected `,` or `)`")),
            }
        }
    }

    fn list(&mut self, close: u8) -> Result<Vec<Node>, SyntaxError> {
        let mut items = Vec::new();
        loop {
            self.skip_ws();
            if self.peek() == Some(close) {
                self.i += 1;
                return Ok(items);
            }
            items.push(self.value()?);
            self.skip_ws();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(c) if c == close => {}
                _ => return Err(self.err("expected `,` or a closing bracket")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = r#"// header
#![enable(implicit_some)]
Scenario(
    name: "x", /* c */
    time: (dt: 1e-5, stop: 2.0,),
    bodies: [Cell(radius: 2.8, centre: (1.0, -2.5e-1)), Cell(radius: 3.0)],
    materials: {"rbc": (kl: 1.0)},
)"#;

    #[test]
    fn paths_round_trip_through_positions() {
        let d = Doc::parse(SRC).unwrap();
        let p = FieldPath::parse("bodies[1].radius").unwrap();
        let n = d.find(&p).unwrap();
        assert_eq!(&SRC[n.start..n.end], "3.0");
        assert_eq!(d.path_at(n.start), p);
        assert_eq!(
            d.position_of(&FieldPath::parse("time.dt").unwrap()),
            (5, 16)
        );
        let m = d
            .find(&FieldPath::parse("materials.rbc.kl").unwrap())
            .unwrap();
        assert_eq!(&SRC[m.start..m.end], "1.0");
    }

    #[test]
    fn overrides_replace_or_insert() {
        let d = Doc::parse(SRC).unwrap();
        let t = d
            .with_value(&FieldPath::parse("time.stop").unwrap(), "4.0")
            .unwrap();
        assert!(t.contains("stop: 4.0,"));
        let t = d
            .with_value(&FieldPath::parse("bodies[1].angle").unwrap(), "0.5")
            .unwrap();
        assert!(t.contains("Cell(radius: 3.0, angle: 0.5)"), "{t}");
        let t = d
            .with_value(&FieldPath::parse("time.extra").unwrap(), "1")
            .unwrap();
        assert!(t.contains("stop: 2.0,extra: 1)"), "{t}");
        let t = d
            .with_value(&FieldPath::parse("outputs.csv.every").unwrap(), "5")
            .unwrap();
        assert!(t.contains("},\noutputs: (csv: (every: 5)))"), "{t}");
        assert!(
            d.with_value(&FieldPath::parse("bodies[7].radius").unwrap(), "1")
                .is_err()
        );
        assert!(
            d.with_value(&FieldPath::parse("name.x").unwrap(), "1")
                .is_err()
        );
    }

    #[test]
    fn bad_paths_are_rejected() {
        for bad in ["", "a.", ".a", "a[x]", "a[1", "a b", "a..b"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad}");
        }
    }
}
