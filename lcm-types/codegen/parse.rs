//! Lexer and parser for LCM's type language, with the checks lcm-gen makes.
//!
//! Grammar (lcm-proj `docs/content/lcm-type-ref.md`, as lcm-gen 1.3.1 accepts it):
//! `file := ["package" ident ("." ident)* ";"] struct*`,
//! `struct := "struct" ident "{" (const | member)* "}"`,
//! `const := "const" type ident "=" literal ("," ident "=" literal)* ";"`,
//! `member := type ident dim* ("," ident dim*)* ";"`, `dim := "[" (integer | ident) "]"`.
//! `//` and `/* */` comments are allowed anywhere; the comment just before an item, or on the
//! same line after it, becomes its documentation.

use super::ast::{
    ConstValue, Constant, Dimension, Member, MemberType, Primitive, Struct, TypeName,
};

/// A syntax or semantic error in a `.lcm` file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// File name as given to the parser.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for ParseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

impl std::error::Error for ParseError {}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Number(String),
    Punct(char),
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
}

#[derive(Debug, Clone)]
struct Comment {
    text: String,
    line: usize,
    end_line: usize,
}

fn lex(file: &str, src: &str) -> Result<(Vec<Token>, Vec<Comment>), ParseError> {
    let err = |line: usize, message: String| ParseError {
        file: file.to_string(),
        line,
        message,
    };
    let chars: Vec<char> = src.chars().collect();
    let mut toks = Vec::new();
    let mut comments = Vec::new();
    let mut i = 0;
    let mut line = 1;
    while i < chars.len() {
        let c = chars[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c == '/' && chars.get(i + 1) == Some(&'/') {
            let start = i + 2;
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
            let text: String = chars[start..i].iter().collect();
            comments.push(Comment {
                text: text.trim().to_string(),
                line,
                end_line: line,
            });
        } else if c == '/' && chars.get(i + 1) == Some(&'*') {
            let first = line;
            let start = i + 2;
            i += 2;
            loop {
                if i + 1 >= chars.len() {
                    return Err(err(first, "unterminated /* comment".into()));
                }
                if chars[i] == '*' && chars[i + 1] == '/' {
                    break;
                }
                if chars[i] == '\n' {
                    line += 1;
                }
                i += 1;
            }
            let body: String = chars[start..i].iter().collect();
            i += 2;
            let text = body
                .lines()
                .map(|l| l.trim().trim_start_matches('*').trim())
                .collect::<Vec<_>>()
                .join("\n");
            comments.push(Comment {
                text: text.trim().to_string(),
                line: first,
                end_line: line,
            });
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            toks.push(Token {
                tok: Tok::Ident(chars[start..i].iter().collect()),
                line,
            });
        } else if c.is_ascii_digit()
            || ((c == '-' || c == '+' || c == '.')
                && chars
                    .get(i + 1)
                    .is_some_and(|d| d.is_ascii_digit() || *d == '.'))
        {
            let start = i;
            i += 1;
            while i < chars.len() {
                let d = chars[i];
                let prev = chars[i - 1];
                let exp_sign = (d == '-' || d == '+')
                    && (prev == 'e' || prev == 'E')
                    && !chars[start..i].iter().any(|&x| x == 'x' || x == 'X');
                if d.is_ascii_alphanumeric() || d == '.' || exp_sign {
                    i += 1;
                } else {
                    break;
                }
            }
            toks.push(Token {
                tok: Tok::Number(chars[start..i].iter().collect()),
                line,
            });
        } else if "{}[];,.=".contains(c) {
            toks.push(Token {
                tok: Tok::Punct(c),
                line,
            });
            i += 1;
        } else {
            return Err(err(line, format!("unexpected character {c:?}")));
        }
    }
    Ok((toks, comments))
}

struct Parser<'a> {
    file: &'a str,
    toks: Vec<Token>,
    pos: usize,
    comments: Vec<Comment>,
    used_comments: Vec<bool>,
}

impl Parser<'_> {
    fn line(&self) -> usize {
        self.toks
            .get(self.pos)
            .or(self.toks.last())
            .map_or(1, |t| t.line)
    }

    fn err<T>(&self, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError {
            file: self.file.to_string(),
            line: self.line(),
            message: message.into(),
        })
    }

    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.tok)
    }

    fn next(&mut self) -> Result<Tok, ParseError> {
        match self.toks.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(t.tok.clone())
            }
            None => self.err("unexpected end of file"),
        }
    }

    fn expect_punct(&mut self, c: char) -> Result<(), ParseError> {
        match self.next()? {
            Tok::Punct(p) if p == c => Ok(()),
            other => {
                self.pos -= 1;
                self.err(format!("expected '{c}', found {}", describe(&other)))
            }
        }
    }

    fn ident(&mut self, what: &str) -> Result<String, ParseError> {
        match self.next()? {
            Tok::Ident(s) => Ok(s),
            other => {
                self.pos -= 1;
                self.err(format!("expected {what}, found {}", describe(&other)))
            }
        }
    }

    fn dotted(&mut self, what: &str) -> Result<Vec<String>, ParseError> {
        let mut parts = vec![self.ident(what)?];
        while self.peek() == Some(&Tok::Punct('.')) {
            self.pos += 1;
            parts.push(self.ident(what)?);
        }
        Ok(parts)
    }

    /// Comment text documenting the item that starts at token `start` and ends at `end`:
    /// unused comments ending on the line before (contiguous block), or on the item's last line.
    fn doc_for(&mut self, start: usize, end: usize) -> String {
        let first_line = self.toks.get(start).map_or(0, |t| t.line);
        let last_line = self.toks.get(end).map_or(first_line, |t| t.line);
        let next_line = self.toks.get(end + 1).map_or(usize::MAX, |t| t.line);
        let mut parts = Vec::new();
        // Block immediately above.
        let mut want = first_line;
        let mut above = Vec::new();
        for (idx, c) in self.comments.iter().enumerate().rev() {
            if self.used_comments[idx] || c.line >= first_line {
                continue;
            }
            if c.end_line + 1 == want || c.end_line == want {
                above.push(idx);
                want = c.line;
            } else if c.end_line < want {
                break;
            }
        }
        above.reverse();
        for idx in above {
            self.used_comments[idx] = true;
            parts.push(self.comments[idx].text.clone());
        }
        // Trailing comment on the item's last line (before the next token's line).
        for (idx, c) in self.comments.iter().enumerate() {
            if !self.used_comments[idx] && c.line == last_line && c.line < next_line {
                self.used_comments[idx] = true;
                parts.push(c.text.clone());
            }
        }
        parts.retain(|p| !p.is_empty());
        parts.join("\n")
    }
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Ident(s) => format!("'{s}'"),
        Tok::Number(s) => format!("number {s}"),
        Tok::Punct(c) => format!("'{c}'"),
    }
}

/// A member as parsed, before type names are resolved against all files.
#[derive(Debug, Clone)]
pub(crate) struct RawMember {
    pub type_parts: Vec<String>,
    pub line: usize,
}

/// A struct as parsed, before resolution.
#[derive(Debug, Clone)]
pub(crate) struct RawStruct {
    pub strukt: Struct,
    pub raw_members: Vec<RawMember>,
    pub line: usize,
}

/// Parses one file's text. Type references stay unresolved until [`resolve`].
pub(crate) fn parse_file(file: &str, src: &str) -> Result<Vec<RawStruct>, ParseError> {
    let (toks, comments) = lex(file, src)?;
    let n = comments.len();
    let mut p = Parser {
        file,
        toks,
        pos: 0,
        comments,
        used_comments: vec![false; n],
    };
    let mut package = Vec::new();
    if p.peek() == Some(&Tok::Ident("package".into())) {
        p.pos += 1;
        package = p.dotted("package name")?;
        p.expect_punct(';')?;
        // The file's leading comment documents the file, not the first struct.
        let upto = p.toks.get(p.pos).map_or(usize::MAX, |t| t.line);
        for (idx, c) in p.comments.iter().enumerate() {
            if c.end_line + 1 < upto && c.line < upto {
                p.used_comments[idx] = true;
            }
        }
    }
    let mut out = Vec::new();
    while let Some(t) = p.peek().cloned() {
        match t {
            Tok::Ident(ref kw) if kw == "struct" => {
                out.push(parse_struct(&mut p, &package)?);
            }
            Tok::Ident(ref kw) if kw == "enum" => {
                return p.err("LCM enums are not supported (deprecated in LCM; use int constants)");
            }
            other => return p.err(format!("expected 'struct', found {}", describe(&other))),
        }
    }
    Ok(out)
}

fn parse_struct(p: &mut Parser<'_>, package: &[String]) -> Result<RawStruct, ParseError> {
    let start = p.pos;
    let line = p.line();
    p.pos += 1; // `struct`
    let name = p.ident("struct name")?;
    let header_end = p.pos - 1;
    let doc = p.doc_for(start, header_end);
    p.expect_punct('{')?;
    let mut strukt = Struct {
        name: TypeName {
            package: package.to_vec(),
            name,
        },
        members: Vec::new(),
        constants: Vec::new(),
        doc,
        source: p.file.to_string(),
    };
    let mut raw_members = Vec::new();
    loop {
        match p.peek().cloned() {
            Some(Tok::Punct('}')) => {
                p.pos += 1;
                break;
            }
            Some(Tok::Ident(kw)) if kw == "const" => parse_const(p, &mut strukt)?,
            Some(Tok::Ident(_)) => parse_member(p, &mut strukt, &mut raw_members)?,
            Some(other) => return p.err(format!("expected a member, found {}", describe(&other))),
            None => return p.err("unexpected end of file inside struct"),
        }
    }
    Ok(RawStruct {
        strukt,
        raw_members,
        line,
    })
}

fn parse_const(p: &mut Parser<'_>, s: &mut Struct) -> Result<(), ParseError> {
    let start = p.pos;
    p.pos += 1; // `const`
    let tname = p.ident("constant type")?;
    let ty = match Primitive::from_lcm_name(&tname) {
        Some(
            t @ (Primitive::Int8
            | Primitive::Int16
            | Primitive::Int32
            | Primitive::Int64
            | Primitive::Float
            | Primitive::Double),
        ) => t,
        _ => return p.err(format!("invalid type for const: '{tname}'")),
    };
    let mut decls = Vec::new();
    loop {
        let name = p.ident("constant name")?;
        p.expect_punct('=')?;
        let text = match p.next()? {
            Tok::Number(t) => t,
            other => {
                p.pos -= 1;
                return p.err(format!("expected a number, found {}", describe(&other)));
            }
        };
        let value = match parse_const_value(ty, &text) {
            Some(v) => v,
            None => {
                return p.err(format!(
                    "invalid {} literal '{text}' for constant {name}",
                    ty.lcm_name()
                ));
            }
        };
        if s.constants.iter().any(|c| c.name == name) || s.members.iter().any(|m| m.name == name) {
            return p.err(format!("duplicate name '{name}'"));
        }
        decls.push(Constant {
            name,
            ty,
            value,
            text,
            doc: String::new(),
        });
        match p.next()? {
            Tok::Punct(',') => continue,
            Tok::Punct(';') => break,
            other => {
                p.pos -= 1;
                return p.err(format!("expected ',' or ';', found {}", describe(&other)));
            }
        }
    }
    let doc = p.doc_for(start, p.pos - 1);
    for mut c in decls {
        c.doc = doc.clone();
        s.constants.push(c);
    }
    Ok(())
}

fn parse_int_literal(text: &str) -> Option<i128> {
    let (neg, body) = match text.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, text.strip_prefix('+').unwrap_or(text)),
    };
    let v = if let Some(hex) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        i128::from_str_radix(hex, 16).ok()?
    } else {
        if body.is_empty() || !body.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        body.parse::<i128>().ok()?
    };
    Some(if neg { -v } else { v })
}

fn parse_const_value(ty: Primitive, text: &str) -> Option<ConstValue> {
    match ty {
        Primitive::Float | Primitive::Double => {
            let v: f64 = text.parse().ok()?;
            v.is_finite().then_some(ConstValue::Float(v))
        }
        _ => {
            let v = parse_int_literal(text)?;
            let (lo, hi) = match ty {
                Primitive::Int8 => (i8::MIN as i128, i8::MAX as i128),
                Primitive::Int16 => (i16::MIN as i128, i16::MAX as i128),
                Primitive::Int32 => (i32::MIN as i128, i32::MAX as i128),
                _ => (i64::MIN as i128, i64::MAX as i128),
            };
            (lo..=hi).contains(&v).then_some(ConstValue::Int(v as i64))
        }
    }
}

fn parse_member(
    p: &mut Parser<'_>,
    s: &mut Struct,
    raw: &mut Vec<RawMember>,
) -> Result<(), ParseError> {
    let start = p.pos;
    let line = p.line();
    let type_parts = p.dotted("type name")?;
    let ty = if type_parts.len() == 1 {
        Primitive::from_lcm_name(&type_parts[0])
    } else {
        None
    };
    let mut decls = Vec::new();
    loop {
        let name = p.ident("member name")?;
        if s.members.iter().any(|m| m.name == name)
            || decls.iter().any(|m: &Member| m.name == name)
            || s.constants.iter().any(|c| c.name == name)
        {
            return p.err(format!("duplicate member name '{name}'"));
        }
        let mut dims = Vec::new();
        while p.peek() == Some(&Tok::Punct('[')) {
            p.pos += 1;
            match p.next()? {
                Tok::Number(text) => {
                    let size = match parse_int_literal(&text) {
                        Some(v) if v > 0 && v <= i32::MAX as i128 => v as usize,
                        Some(_) => return p.err("constant array size must be > 0"),
                        None => return p.err(format!("invalid array size '{text}'")),
                    };
                    dims.push(Dimension::Const { size, text });
                }
                Tok::Ident(var) => {
                    let target = s
                        .members
                        .iter()
                        .chain(decls.iter())
                        .find(|m: &&Member| m.name == var);
                    match target {
                        None => {
                            return p.err(format!(
                                "unknown variable array index '{var}': index variables must be \
                                 declared before the array"
                            ));
                        }
                        Some(m) => {
                            let ok = m.dims.is_empty()
                                && matches!(m.ty, MemberType::Primitive(t) if t.is_integer());
                            if !ok {
                                return p.err(format!(
                                    "array dimension '{var}' must be a scalar integer member"
                                ));
                            }
                        }
                    }
                    dims.push(Dimension::Var(var));
                }
                other => {
                    p.pos -= 1;
                    return p.err(format!(
                        "expected an array size, found {}",
                        describe(&other)
                    ));
                }
            }
            p.expect_punct(']')?;
        }
        decls.push(Member {
            name,
            ty: match ty {
                Some(t) => MemberType::Primitive(t),
                // Resolved later, once every file is parsed.
                None => MemberType::Struct(TypeName {
                    package: Vec::new(),
                    name: String::new(),
                }),
            },
            dims,
            doc: String::new(),
        });
        match p.next()? {
            Tok::Punct(',') => continue,
            Tok::Punct(';') => break,
            other => {
                p.pos -= 1;
                return p.err(format!("expected ',' or ';', found {}", describe(&other)));
            }
        }
    }
    let doc = p.doc_for(start, p.pos - 1);
    for mut m in decls {
        m.doc = doc.clone();
        s.members.push(m);
        raw.push(RawMember {
            type_parts: type_parts.clone(),
            line,
        });
    }
    Ok(())
}

/// Resolves every struct-typed member against the full set of parsed structs: an unqualified
/// name means the member's own package, a dotted name is fully qualified.
pub(crate) fn resolve(raw: Vec<RawStruct>) -> Result<Vec<Struct>, ParseError> {
    let names: Vec<TypeName> = raw.iter().map(|r| r.strukt.name.clone()).collect();
    for (i, r) in raw.iter().enumerate() {
        if names[..i].contains(&r.strukt.name) {
            return Err(ParseError {
                file: r.strukt.source.clone(),
                line: r.line,
                message: format!("type {} is defined twice", r.strukt.name),
            });
        }
    }
    let mut out = Vec::with_capacity(raw.len());
    for r in raw {
        let mut s = r.strukt;
        for (m, rm) in s.members.iter_mut().zip(&r.raw_members) {
            if let MemberType::Struct(_) = m.ty {
                let wanted = if rm.type_parts.len() == 1 {
                    TypeName {
                        package: s.name.package.clone(),
                        name: rm.type_parts[0].clone(),
                    }
                } else {
                    let (name, pkg) = rm.type_parts.split_last().expect("dotted() returns >= 1");
                    TypeName {
                        package: pkg.to_vec(),
                        name: name.clone(),
                    }
                };
                if !names.contains(&wanted) {
                    return Err(ParseError {
                        file: s.source.clone(),
                        line: rm.line,
                        message: format!("unknown type '{}' of member '{}'", wanted, m.name),
                    });
                }
                m.ty = MemberType::Struct(wanted);
            }
        }
        out.push(s);
    }
    // A struct that contains itself by value (not through a variable-length array) has no
    // finite encoding.
    for s in &out {
        if let Some(path) = by_value_cycle(&out, &s.name, &s.name, &mut Vec::new()) {
            return Err(ParseError {
                file: s.source.clone(),
                line: 1,
                message: format!("{} contains itself by value ({path})", s.name),
            });
        }
    }
    Ok(out)
}

fn by_value_cycle(
    all: &[Struct],
    root: &TypeName,
    at: &TypeName,
    seen: &mut Vec<TypeName>,
) -> Option<String> {
    if seen.contains(at) {
        return None;
    }
    seen.push(at.clone());
    let s = all.iter().find(|s| &s.name == at)?;
    for m in &s.members {
        if let MemberType::Struct(t) = &m.ty {
            let by_value = m.dims.iter().all(|d| matches!(d, Dimension::Const { .. }));
            if !by_value {
                continue;
            }
            if t == root {
                return Some(format!("{}.{}", at, m.name));
            }
            if let Some(rest) = by_value_cycle(all, root, t, seen) {
                return Some(format!("{}.{} -> {}", at, m.name, rest));
            }
        }
    }
    None
}
