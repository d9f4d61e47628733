//! The architecture checked by `cargo test`, in the style of rust-analyzer's tidy tests: the
//! source tree is read as text (its `use` lines and its `crate::` / `super::` paths, with
//! comments and string literals taken out), and each rule below fails with one line per
//! offence naming the file, the line and the rule:
//!
//! - `core-layers`: a module of `core` imports only its own floor and the floors below
//!   (ARCHITECTURE.md, *Layers* under Invariants; the table is [`FLOORS`]), and inside
//!   `filter` the families never import the registry (`FILTER_FLOORS`);
//! - `egui-outside-ui`: `egui`, `eframe` and their sibling crates are used in `app/src` only
//!   under `app/src/viewer/ui/` (the egui drawing and the eframe glue);
//! - `filter-name`: no code outside the registry (`core/src/filter/kind.rs`) compares a string
//!   with a filter's name: it asks `FilterKind` instead;
//! - `file-length`: no source file is over [`MAX_LINES`] lines before its `#[cfg(test)]`
//!   module (the developers' guide: files hold one idea).
//!
//! The checks themselves are tested on planted offences at the end of this file, so a rule
//! that stopped seeing its offence would fail here too.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use footprint_core::filter::FilterKind;

/// The floors of `core`'s modules, bottom to top (ARCHITECTURE.md, *Layers*). A module may
/// import its own floor and the floors below. `testing` builds its fixtures from floors 2 to
/// 4 and so stands on floor 5, beside `filter`; only test code and `fuzzing` use it. A new
/// module of `core` must be placed here (and in ARCHITECTURE.md) before this test passes.
const FLOORS: &[(&str, u32)] = &[
    ("fastmath", 1),
    ("camera", 1),
    ("raster", 1),
    ("geometry", 2),
    ("texture", 2),
    ("integrate", 3),
    ("scene", 3),
    ("footprint", 4),
    ("bvh", 4),
    ("filter", 5),
    ("testing", 5),
    ("render", 6),
    ("metrics", 7),
    ("values", 7),
    ("shimmer", 8),
    ("inspect", 8),
    ("fuzzing", 9),
];

/// The floors inside `core/src/filter/` (ARCHITECTURE.md, *Layers*, item 5): the families use
/// `interface`, `options`, `prepared` and `point`, `closed_form` also `quadtree` (its
/// fallback), none uses `kind`, the registry, which stands on top.
const FILTER_FLOORS: &[(&str, u32)] = &[
    ("interface", 1),
    ("options", 1),
    ("prepared", 1),
    ("point", 2),
    ("quadtree", 3),
    ("mip", 3),
    ("reference", 3),
    ("aniso", 4),
    ("gpu", 4),
    ("stf", 3),
    ("closed_form", 4),
    ("kind", 5),
];

/// The most lines a source file may hold before its `#[cfg(test)]` module.
const MAX_LINES: usize = 1200;

/// The crates of the egui stack, which only `app/src/viewer/ui/` may name.
const EGUI_CRATES: &[&str] = &[
    "egui",
    "eframe",
    "egui_kittest",
    "egui_plot",
    "egui_wgpu",
    "egui_extras",
];

/// Where the egui stack may be used.
const UI_FOLDER: &str = "app/src/viewer/ui/";

/// The filter registry: the one file that may match filter names.
const FILTER_REGISTRY: &str = "core/src/filter/kind.rs";

/// One source file: its path relative to the workspace root (with `/`) and its text.
struct SourceFile {
    path: String,
    text: String,
}

/// A source file with its comments removed, in two views of the same length and lines:
/// `code` keeps string literals, `bare` blanks their contents too (quotes kept).
struct Lexed {
    code: String,
    bare: String,
    /// Every string literal: the byte range of its contents in `code`.
    strings: Vec<std::ops::Range<usize>>,
    /// Byte offsets where each line starts.
    line_starts: Vec<usize>,
    /// The byte offset of the `#[cfg(test)]` that opens the file's test module, if any.
    test_start: Option<usize>,
}

impl Lexed {
    /// The 1-based line of byte `offset`.
    fn line_of(&self, offset: usize) -> usize {
        self.line_starts.partition_point(|&s| s <= offset)
    }

    /// Whether `offset` lies in the file's test module.
    fn in_tests(&self, offset: usize) -> bool {
        self.test_start.is_some_and(|t| offset >= t)
    }
}

/// Takes the comments out of Rust source (line, block and doc comments; nested block
/// comments), keeping strings in `code` and blanking them in `bare`; character literals are
/// told from lifetimes so that `'"'` opens no string.
fn lex(text: &str) -> Lexed {
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let mut code = String::with_capacity(text.len());
    let mut bare = String::with_capacity(text.len());
    let mut strings = Vec::new();
    // Blanks keep the byte length of what they replace, so offsets agree with `text`.
    let blank = |c: char| {
        if c == '\n' {
            "\n".to_owned()
        } else {
            " ".repeat(c.len_utf8())
        }
    };
    let at = |i: usize| chars.get(i).map(|&(_, c)| c);
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i].1;
        // `r` opens a raw string unless it ends an identifier (`br"…"` is a raw byte string).
        let prev_ident = i > 0
            && is_ident(chars[i - 1].1)
            && !(chars[i - 1].1 == 'b' && (i < 2 || !is_ident(chars[i - 2].1)));
        if c == '/' && at(i + 1) == Some('/') {
            while i < chars.len() && chars[i].1 != '\n' {
                code.push_str(&blank(chars[i].1));
                bare.push_str(&blank(chars[i].1));
                i += 1;
            }
        } else if c == '/' && at(i + 1) == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i].1 == '/' && at(i + 1) == Some('*') {
                    depth += 1;
                    code.push_str("  ");
                    bare.push_str("  ");
                    i += 2;
                } else if chars[i].1 == '*' && at(i + 1) == Some('/') {
                    depth -= 1;
                    code.push_str("  ");
                    bare.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    code.push_str(&blank(chars[i].1));
                    bare.push_str(&blank(chars[i].1));
                    i += 1;
                }
            }
        } else if c == '"'
            || (c == 'r'
                && !prev_ident
                && matches!(at(i + 1), Some('"' | '#'))
                && raw_string_hashes(&chars, i + 1).is_some())
        {
            // A plain string (escapes skipped) or a raw one, r"…" or r#"…"#.
            let raw = if c == 'r' {
                raw_string_hashes(&chars, i + 1)
            } else {
                None
            };
            let open = match raw {
                Some(h) => 1 + h + 1,
                None => 1,
            };
            for &(_, o) in &chars[i..i + open] {
                code.push(o);
                bare.push(o);
            }
            i += open;
            let start = code.len();
            while i < chars.len() {
                let s = chars[i].1;
                let closes = match raw {
                    Some(h) => s == '"' && (1..=h).all(|k| at(i + k) == Some('#')),
                    None => s == '"',
                };
                if closes {
                    break;
                }
                if raw.is_none() && s == '\\' && i + 1 < chars.len() {
                    code.push(s);
                    bare.push(' ');
                    i += 1;
                }
                code.push(chars[i].1);
                bare.push_str(&blank(chars[i].1));
                i += 1;
            }
            strings.push(start..code.len());
            let close = 1 + raw.unwrap_or(0);
            for _ in 0..close {
                if i < chars.len() {
                    code.push(chars[i].1);
                    bare.push(chars[i].1);
                    i += 1;
                }
            }
        } else if c == '\'' {
            // A character literal ('a', '\n', '\''), else a lifetime or a label.
            let len = if at(i + 1) == Some('\\') {
                let mut j = i + 3;
                while j < chars.len() && chars[j].1 != '\'' {
                    j += 1;
                }
                j + 1 - i
            } else if at(i + 2) == Some('\'') {
                3
            } else {
                1
            };
            for &(_, o) in &chars[i..(i + len).min(chars.len())] {
                code.push(o);
                if len == 1 || o == '\'' {
                    bare.push(o);
                } else {
                    bare.push_str(&blank(o));
                }
            }
            i += len;
        } else {
            code.push(c);
            bare.push(c);
            i += 1;
        }
    }
    let line_starts = std::iter::once(0)
        .chain(code.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let test_start = test_module_start(&bare);
    Lexed {
        code,
        bare,
        strings,
        line_starts,
        test_start,
    }
}

/// The number of `#` of a raw string whose `r` stands just before `from`, if one opens there.
fn raw_string_hashes(chars: &[(usize, char)], from: usize) -> Option<usize> {
    let mut h = 0;
    while chars.get(from + h).is_some_and(|&(_, c)| c == '#') {
        h += 1;
    }
    (chars.get(from + h).map(|&(_, c)| c) == Some('"')).then_some(h)
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The offset of the `#[cfg(test)]` line (at the start of a line) whose item, after any
/// further attributes, is a `mod`.
fn test_module_start(bare: &str) -> Option<usize> {
    let mut offset = 0;
    let lines: Vec<&str> = bare.split_inclusive('\n').collect();
    for (n, line) in lines.iter().enumerate() {
        if line.trim_end() == "#[cfg(test)]" {
            let item = lines[n + 1..]
                .iter()
                .map(|l| l.trim())
                .find(|l| !l.is_empty() && !l.starts_with("#["));
            if item.is_some_and(|l| l.starts_with("mod ") || l.starts_with("pub mod ")) {
                return Some(offset);
            }
        }
        offset += line.len();
    }
    None
}

/// Whether a file is test code as a whole: an integration test or a file of a test module
/// kept in a folder of its own (`…/tests/…`, `tests.rs`), and the `tests` crate.
fn is_test_file(path: &str) -> bool {
    path.split('/').any(|part| part == "tests") || path.ends_with("/tests.rs")
}

/// Every `.rs` file under `root`, build outputs, hidden folders and fuzz corpora left out.
fn read_tree(root: &Path) -> Vec<SourceFile> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<SourceFile>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.expect("readable folder entry").path())
            .collect();
        entries.sort();
        for path in entries {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if path.is_dir() {
                if !name.starts_with('.')
                    && !matches!(name.as_str(), "target" | "corpus" | "artifacts")
                {
                    walk(root, &path, out);
                }
            } else if name.ends_with(".rs") {
                let rel = path.strip_prefix(root).unwrap();
                let rel = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join("/");
                let text = std::fs::read_to_string(&path)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                out.push(SourceFile { path: rel, text });
            }
        }
    }
    let mut out = Vec::new();
    walk(root, root, &mut out);
    assert!(
        out.iter().any(|f| f.path == "core/src/lib.rs")
            && out.iter().any(|f| f.path == "app/src/lib.rs"),
        "{}: not the workspace root (no core/src/lib.rs or app/src/lib.rs)",
        root.display()
    );
    out
}

fn workspace_files() -> Vec<SourceFile> {
    read_tree(&footprint_tests::workspace_root())
}

/// The module path of a file of `core/src` (`filter/kind.rs` → `filter::kind`, `bvh.rs` →
/// `bvh`, `lib.rs` → the root), or `None` for a file outside it.
fn core_module_path(path: &str) -> Option<Vec<String>> {
    let rest = path.strip_prefix("core/src/")?;
    let rest = rest.strip_suffix(".rs")?;
    let mut parts: Vec<String> = rest.split('/').map(str::to_owned).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    Some(parts)
}

/// The names a `mod.rs` or `lib.rs` hands on with `pub use <module>::…`, each with the
/// module it comes from; `pub use <crate>;` (an external crate) maps to itself.
fn reexports(text: &str) -> HashMap<String, String> {
    let bare = lex(text).bare;
    let mut map = HashMap::new();
    for statement in bare.split(';') {
        let s = statement.trim();
        let Some(rest) = s.strip_prefix("pub use ") else {
            continue;
        };
        let rest: String = rest.split_whitespace().collect();
        let rest = rest.strip_prefix("self::").unwrap_or(&rest);
        let (module, names) = rest.split_once("::").unwrap_or((rest, rest));
        for name in names
            .split(|c: char| !is_ident(c))
            .filter(|n| !n.is_empty())
        {
            map.insert(name.to_owned(), module.to_owned());
        }
    }
    map
}

/// A path a file names: its segments after `crate::`, or resolved from `super::`, and the
/// byte offset where it starts.
struct UsedPath {
    segments: Vec<String>,
    offset: usize,
}

/// Every `crate::…` and `super::…` path in `lexed` outside its test module, resolved against
/// `module` (the file's module path); a brace group (`crate::{a, b::c}`) gives one path per
/// entry.
fn used_paths(lexed: &Lexed, module: &[String]) -> Vec<UsedPath> {
    let bare = lexed.bare.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bare.len() {
        let starts_word = i == 0
            || !(is_ident(bare[i - 1] as char) || bare[i - 1] == b'$' || bare[i - 1] == b':');
        let rest = &lexed.bare[i..];
        let (base, mut j) = if starts_word && rest.starts_with("crate::") {
            (Vec::new(), i + "crate::".len())
        } else if starts_word && rest.starts_with("super::") {
            let mut base = module.to_vec();
            let mut j = i;
            while lexed.bare[j..].starts_with("super::") {
                base.pop();
                j += "super::".len();
            }
            (base, j)
        } else {
            i += 1;
            continue;
        };
        if lexed.in_tests(i) {
            break;
        }
        while j < bare.len() && (bare[j] as char).is_whitespace() {
            j += 1;
        }
        // Each entry of a brace group is reported at its own line.
        let tails = if bare.get(j) == Some(&b'{') {
            let close = matching_brace(&lexed.bare, j);
            top_level_entries(&lexed.bare[j + 1..close])
                .into_iter()
                .map(|(k, tail)| (j + 1 + k, tail))
                .collect()
        } else {
            vec![(i, path_head(&lexed.bare[j..]))]
        };
        for (offset, tail) in tails {
            let mut segments = base.clone();
            segments.extend(tail.into_iter().filter(|s| s != "self"));
            if !segments.is_empty() {
                out.push(UsedPath { segments, offset });
            }
        }
        i = j;
    }
    out
}

/// The offset of the `}` that closes the `{` at `open`.
fn matching_brace(text: &str, open: usize) -> usize {
    let mut depth = 0;
    for (k, c) in text[open..].char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return open + k;
                }
            }
            _ => {}
        }
    }
    text.len()
}

/// The leading segments of each comma-separated entry of a brace group, with the offset in
/// `group` where the entry starts.
fn top_level_entries(group: &str) -> Vec<(usize, Vec<String>)> {
    let mut entries = Vec::new();
    let mut depth = 0;
    let mut start = 0;
    for (k, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                entries.push(start..k);
                start = k + 1;
            }
            _ => {}
        }
    }
    entries.push(start..group.len());
    entries
        .into_iter()
        .map(|r| {
            let entry = &group[r.clone()];
            let lead = entry.len() - entry.trim_start().len();
            (r.start + lead, path_head(entry))
        })
        .filter(|(_, p)| !p.is_empty())
        .collect()
}

/// The leading segments of a path (`a::b::{c, d}` → `[a, b]`, `a::b::C` → `[a, b, C]`).
fn path_head(text: &str) -> Vec<String> {
    let mut segments = Vec::new();
    let mut rest = text.trim_start();
    loop {
        let end = rest.find(|c: char| !is_ident(c)).unwrap_or(rest.len());
        if end == 0 {
            break;
        }
        segments.push(rest[..end].to_owned());
        rest = rest[end..].trim_start();
        match rest.strip_prefix("::") {
            Some(r) => rest = r.trim_start(),
            None => break,
        }
    }
    segments
}

/// Rule `core-layers` over the files of `core/src`.
fn layer_violations(files: &[SourceFile]) -> Vec<String> {
    let floors: HashMap<&str, u32> = FLOORS.iter().copied().collect();
    let filter_floors: HashMap<&str, u32> = FILTER_FLOORS.iter().copied().collect();
    let text_of = |p: &str| files.iter().find(|f| f.path == p).map(|f| f.text.as_str());
    let root_names = reexports(text_of("core/src/lib.rs").unwrap_or(""));
    let filter_names = reexports(text_of("core/src/filter/mod.rs").unwrap_or(""));
    let mut out = Vec::new();

    // The table names exactly the modules `lib.rs` declares.
    if let Some(lib) = text_of("core/src/lib.rs") {
        let bare = lex(lib).bare;
        let declared: Vec<(usize, &str)> = bare
            .lines()
            .enumerate()
            .filter_map(|(n, l)| {
                Some((n + 1, l.trim().strip_prefix("pub mod ")?.strip_suffix(';')?))
            })
            .collect();
        for &(line, m) in &declared {
            if !floors.contains_key(m) {
                out.push(format!(
                    "core/src/lib.rs:{line}: core-layers: module `{m}` stands on no floor: add it to FLOORS in tests/tests/tidy.rs and to ARCHITECTURE.md's Layers"
                ));
            }
        }
        for (m, _) in FLOORS {
            if !declared.iter().any(|&(_, d)| d == *m) {
                out.push(format!(
                    "core/src/lib.rs:1: core-layers: FLOORS in tests/tests/tidy.rs names `{m}`, which core does not declare"
                ));
            }
        }
    }

    for file in files {
        let Some(module) = core_module_path(&file.path) else {
            continue;
        };
        if is_test_file(&file.path) || module.is_empty() {
            continue;
        }
        let own = module[0].as_str();
        let Some(&own_floor) = floors.get(own) else {
            continue;
        };
        let lexed = lex(&file.text);
        for used in used_paths(&lexed, &module) {
            let line = lexed.line_of(used.offset);
            let first = used.segments[0].as_str();
            // A name the crate root hands on counts as the module it comes from.
            let target = if floors.contains_key(first) {
                first.to_owned()
            } else {
                match root_names.get(first) {
                    Some(m) => m.clone(),
                    None => continue,
                }
            };
            if target == own {
                if own == "filter" && module.len() > 1 {
                    let from = module[1].as_str();
                    let Some(second) = used.segments.get(1) else {
                        continue;
                    };
                    let to = filter_names
                        .get(second)
                        .map(String::as_str)
                        .unwrap_or(second);
                    if let (Some(&a), Some(&b)) = (filter_floors.get(from), filter_floors.get(to))
                        && b > a
                    {
                        out.push(format!(
                            "{}:{line}: core-layers: filter::{from} (floor {a} inside filter) imports filter::{to} (floor {b}): the families never use the registry or a family above them (ARCHITECTURE.md, Layers)",
                            file.path
                        ));
                    }
                }
                continue;
            }
            let Some(&target_floor) = floors.get(target.as_str()) else {
                continue;
            };
            if target_floor > own_floor {
                out.push(format!(
                    "{}:{line}: core-layers: {own} (floor {own_floor}) imports {} ({target}, floor {target_floor}): a module imports only its own floor and those below (ARCHITECTURE.md, Layers)",
                    file.path,
                    used.segments.join("::"),
                ));
            }
        }
    }
    out
}

/// Rule `egui-outside-ui` over the files of `app/src`: one line per file, at its first use.
fn egui_violations(files: &[SourceFile]) -> Vec<String> {
    let mut out = Vec::new();
    for file in files {
        if !file.path.starts_with("app/src/") || file.path.starts_with(UI_FOLDER) {
            continue;
        }
        let lexed = lex(&file.text);
        let mut uses: BTreeMap<usize, &str> = BTreeMap::new();
        for (n, line) in lexed.bare.lines().enumerate() {
            for krate in EGUI_CRATES {
                if names_crate(line, krate) {
                    uses.entry(n + 1).or_insert(krate);
                }
            }
        }
        if let Some((&line, krate)) = uses.iter().next() {
            let more = uses.len() - 1;
            let more = if more > 0 {
                format!(" (and {more} more lines in this file)")
            } else {
                String::new()
            };
            out.push(format!(
                "{}:{line}: egui-outside-ui: uses `{krate}`{more}; the egui stack belongs under {UI_FOLDER} (the drawing and the eframe glue)",
                file.path
            ));
        }
    }
    out
}

/// Whether `line` names crate `krate` as a path's root: `krate::…`, `use krate;`,
/// `use krate as …`, `extern crate krate`.
fn names_crate(line: &str, krate: &str) -> bool {
    let bytes = line.as_bytes();
    let mut from = 0;
    while let Some(k) = line[from..].find(krate) {
        let start = from + k;
        let end = start + krate.len();
        from = end;
        let before = start.checked_sub(1).map(|b| bytes[b] as char);
        if before.is_some_and(|c| is_ident(c) || c == ':' || c == '$' || c == '.') {
            continue;
        }
        if line[end..].chars().next().is_some_and(is_ident) {
            continue;
        }
        let after = line[end..].trim_start();
        let head = line[..start].trim_end();
        if after.starts_with("::")
            || ((head.ends_with("use") || head.ends_with("extern crate"))
                && (after.starts_with(';') || after.starts_with("as ")))
        {
            return true;
        }
    }
    false
}

/// Every name the registry gives a filter, with the `-gauss` variants `bench` accepts.
fn filter_names() -> HashSet<String> {
    let mut names = HashSet::new();
    for kind in FilterKind::ALL {
        names.insert(kind.name().to_owned());
        if kind.integrates_box() {
            names.insert(format!("{}-gauss", kind.name()));
        }
    }
    names
}

/// Methods that compare their receiver with their argument.
const COMPARING_METHODS: &[&str] = &[
    "eq",
    "ne",
    "starts_with",
    "ends_with",
    "eq_ignore_ascii_case",
    "strip_prefix",
    "strip_suffix",
];

/// Rule `filter-name` over the code (not the tests) of `core/src` and `app/src`.
fn filter_name_violations(files: &[SourceFile], names: &HashSet<String>) -> Vec<String> {
    let mut out = Vec::new();
    for file in files {
        let scanned = file.path.starts_with("core/src/") || file.path.starts_with("app/src/");
        if !scanned || file.path == FILTER_REGISTRY || is_test_file(&file.path) {
            continue;
        }
        let lexed = lex(&file.text);
        for range in &lexed.strings {
            let literal = &lexed.code[range.clone()];
            if !names.contains(literal) || lexed.in_tests(range.start) {
                continue;
            }
            // The code around the literal, quotes excluded.
            let before = lexed.bare[..range.start - 1].trim_end();
            let after = lexed.bare[range.end + 1..].trim_start();
            let after_parens = after.trim_start_matches(|c: char| c == ')' || c.is_whitespace());
            let compared_before = before.ends_with("==")
                || before.ends_with("!=")
                || (before.ends_with('|') && !before.ends_with("||"))
                || COMPARING_METHODS
                    .iter()
                    .any(|m| before.ends_with(&format!(".{m}(")))
                || in_matches_macro(before);
            let compared_after = after.starts_with("==")
                || after.starts_with("!=")
                || after_parens.starts_with("=>")
                || (after.starts_with('|') && !after.starts_with("||"))
                || after.starts_with("if ")
                || (after_parens.starts_with('=')
                    && !after_parens.starts_with("==")
                    && statement_of(before).contains("let "))
                || after.starts_with(".eq(")
                || after.starts_with(".ne(");
            if compared_before || compared_after {
                out.push(format!(
                    "{}:{}: filter-name: compares a string with the filter name \"{literal}\"; ask the registry ({FILTER_REGISTRY}: FilterKind) instead",
                    file.path,
                    lexed.line_of(range.start)
                ));
            }
        }
    }
    out
}

/// The code of the statement that `before` ends in (from the last `;`, `{` or `}`).
fn statement_of(before: &str) -> &str {
    &before[before.rfind([';', '{', '}']).map_or(0, |k| k + 1)..]
}

/// Whether the code just before a literal is inside a `matches!(…, ` in the same statement.
fn in_matches_macro(before: &str) -> bool {
    let statement = statement_of(before);
    statement.contains("matches!(") && statement.trim_end().ends_with(',')
}

/// Rule `file-length` over every source file that is not test code as a whole.
fn length_violations(files: &[SourceFile]) -> Vec<String> {
    let mut out = Vec::new();
    for file in files {
        if is_test_file(&file.path) {
            continue;
        }
        let lexed = lex(&file.text);
        let lines = match lexed.test_start {
            Some(t) => lexed.line_of(t) - 1,
            None => file.text.lines().count(),
        };
        if lines > MAX_LINES {
            out.push(format!(
                "{}:{}: file-length: {lines} lines before its #[cfg(test)] module (at most {MAX_LINES}: a file holds one idea)",
                file.path,
                MAX_LINES + 1
            ));
        }
    }
    out
}

fn assert_none(rule: &str, violations: Vec<String>) {
    assert!(
        violations.is_empty(),
        "{rule}: {} offences:\n{}",
        violations.len(),
        violations.join("\n")
    );
}

#[test]
fn core_modules_import_only_their_floor_and_below() {
    assert_none("core-layers", layer_violations(&workspace_files()));
}

#[test]
fn egui_is_used_only_under_viewer_ui() {
    assert_none("egui-outside-ui", egui_violations(&workspace_files()));
}

#[test]
fn filter_names_are_matched_only_in_the_registry() {
    assert_none(
        "filter-name",
        filter_name_violations(&workspace_files(), &filter_names()),
    );
}

#[test]
fn no_source_file_is_over_1200_lines_before_its_tests() {
    assert_none("file-length", length_violations(&workspace_files()));
}

// The rules on planted offences: each must see its own, and nothing else.

fn file(path: &str, text: &str) -> SourceFile {
    SourceFile {
        path: path.to_owned(),
        text: text.to_owned(),
    }
}

/// A minimal core: the crate root as the real one declares it, for the layer rule.
fn core_root() -> SourceFile {
    let mods: String = FLOORS
        .iter()
        .map(|(m, _)| format!("pub mod {m};\n"))
        .collect();
    file(
        "core/src/lib.rs",
        &format!("{mods}pub use glam;\npub use integrate::{{Integral, Rect}};\n"),
    )
}

#[test]
fn the_layer_rule_sees_an_import_up_and_nothing_else() {
    let files = [
        core_root(),
        file("core/src/filter/mod.rs", "pub use kind::FilterKind;\n"),
        // Allowed: down, own floor, own module, an external crate re-exported at the root,
        // comments and strings, and the test module.
        file(
            "core/src/geometry.rs",
            "use crate::fastmath::min_f;\nuse crate::texture::Texture;\nuse crate::glam::Vec2;\n\
             // use crate::render::Framebuffer;\nconst S: &str = \"crate::render::x\";\n\
             #[cfg(test)]\nmod tests {\n    use crate::render::Framebuffer;\n}\n",
        ),
        // Offences: a path up, a brace group with one entry up, a root re-export of a
        // higher module, and `super::` climbing out of a folder into a higher module.
        file(
            "core/src/integrate/sat.rs",
            "use crate::geometry::Rect;\nfn f() { crate::footprint::lod::auto(); }\n",
        ),
        file(
            "core/src/camera.rs",
            "use crate::{\n    fastmath::x,\n    geometry::{Rect, clip},\n};\nuse crate::Integral;\n",
        ),
        file(
            "core/src/scene/gltf_load.rs",
            "use super::super::render::Pass;\nuse super::gltf_validate::check;\n",
        ),
        // Inside filter: a family importing the registry, directly and through mod.rs.
        file(
            "core/src/filter/mip.rs",
            "use crate::filter::point::zero_area_lookup;\nuse crate::filter::kind::FilterKind;\nuse super::FilterKind;\n",
        ),
    ];
    let v = layer_violations(&files);
    let places: Vec<&str> = v.iter().map(|m| m.split(": ").next().unwrap()).collect();
    assert_eq!(
        places,
        [
            "core/src/integrate/sat.rs:2",
            "core/src/camera.rs:3",
            "core/src/camera.rs:5",
            "core/src/scene/gltf_load.rs:1",
            "core/src/filter/mip.rs:2",
            "core/src/filter/mip.rs:3",
        ],
        "{v:#?}"
    );
    assert!(v.iter().all(|m| m.contains(": core-layers: ")), "{v:#?}");
    assert!(
        v[0].contains("integrate (floor 3) imports footprint::lod::auto (footprint, floor 4)"),
        "{}",
        v[0]
    );
}

#[test]
fn the_layer_rule_wants_every_module_on_a_floor() {
    let mut root = core_root();
    root.text.push_str("pub mod planted;\n");
    let v = layer_violations(&[root]);
    assert_eq!(v.len(), 1, "{v:#?}");
    assert!(
        v[0].contains("module `planted` stands on no floor"),
        "{}",
        v[0]
    );
}

#[test]
fn the_egui_rule_sees_each_file_outside_the_ui_folder_once() {
    let files = [
        file(
            "app/src/viewer/ui/menu.rs",
            "use egui::Ui;\nfn f(ui: &mut egui::Ui) {}\n",
        ),
        file(
            "app/src/viewer/logic.rs",
            "// egui::Context is not named here\nconst S: &str = \"egui::Ui\";\nfn f() {}\nfn g(c: &eframe::egui::Context) {}\nuse egui_plot::Plot;\n",
        ),
        file(
            "app/src/cli/view.rs",
            "fn run() { let _ = eframe::run_native; }\n",
        ),
        file(
            "app/src/cli/args.rs",
            "struct Reguix; fn egui() {} fn my_egui::x() {}\n",
        ),
        file("core/src/render/jobs.rs", "use egui::Ui;\n"),
    ];
    let v = egui_violations(&files);
    assert_eq!(v.len(), 2, "{v:#?}");
    assert!(
        v[0].starts_with(
            "app/src/viewer/logic.rs:4: egui-outside-ui: uses `eframe` (and 1 more lines"
        ),
        "{}",
        v[0]
    );
    assert!(
        v[1].starts_with("app/src/cli/view.rs:1: egui-outside-ui: uses `eframe`"),
        "{}",
        v[1]
    );
}

#[test]
fn the_filter_name_rule_sees_comparisons_outside_the_registry() {
    let names = filter_names();
    let files = [
        file(
            FILTER_REGISTRY,
            "fn f(n: &str) -> bool { n == \"bilinear\" }\n",
        ),
        file(
            "app/src/cli/bench.rs",
            "fn a(v: &V) -> bool { v.label == \"bilinear\" }\n\
             fn b(s: &str) { match s { \"quadtree\" | \"sat\" => {} _ => {} } }\n\
             fn c(s: Option<&str>) { if let Some(\"closed-form\") = s {} match s { Some(\"ewa\") => {} _ => {} } }\n\
             fn d(s: &str) -> bool { s.starts_with(\"trilinear\") || matches!(s, \"nearest\") }\n\
             fn e(s: &str) -> bool { \"reference\" != s }\n",
        ),
        // Not comparisons: a name as a value, a message, a comment, a test.
        file(
            "app/src/viewer/app.rs",
            "fn f() { variant(\"bilinear\"); let x = \"quadtree\"; m.get(\"reference\"); }\n\
             // if label == \"bilinear\"\n#[cfg(test)]\nmod tests {\n    fn t(s: &str) -> bool { s == \"sat\" }\n}\n",
        ),
        file(
            "tests/tests/render_cli.rs",
            "fn t(s: &str) -> bool { s == \"nearest\" }\n",
        ),
    ];
    let v = filter_name_violations(&files, &names);
    let places: Vec<&str> = v.iter().map(|m| m.split(": ").next().unwrap()).collect();
    assert_eq!(
        places,
        [
            "app/src/cli/bench.rs:1",
            "app/src/cli/bench.rs:2",
            "app/src/cli/bench.rs:2",
            "app/src/cli/bench.rs:3",
            "app/src/cli/bench.rs:3",
            "app/src/cli/bench.rs:4",
            "app/src/cli/bench.rs:4",
            "app/src/cli/bench.rs:5",
        ],
        "{v:#?}"
    );
    assert!(
        v[0].contains("filter-name: compares a string with the filter name \"bilinear\""),
        "{}",
        v[0]
    );
}

#[test]
fn the_length_rule_counts_the_lines_before_the_test_module() {
    let long = "fn f() {}\n".repeat(MAX_LINES + 1);
    let short_with_tests = format!(
        "{}#[cfg(test)]\nmod tests {{\n{}}}\n",
        "fn f() {}\n".repeat(MAX_LINES),
        "fn t() {}\n".repeat(2 * MAX_LINES)
    );
    let files = [
        file("core/src/render/jobs.rs", &long),
        file("core/src/inspect.rs", &short_with_tests),
        file("core/src/render/tests/doubles.rs", &long),
        file("core/tests/hostile_gltf.rs", &long),
    ];
    let v = length_violations(&files);
    assert_eq!(
        v,
        [format!(
            "core/src/render/jobs.rs:1201: file-length: {} lines before its #[cfg(test)] module (at most 1200: a file holds one idea)",
            MAX_LINES + 1
        )]
    );
}

#[test]
fn the_lexer_keeps_offsets_and_tells_strings_from_chars_and_lifetimes() {
    let text = "let c = '\"'; // \"not a string\"\nfn f<'a>(x: &'a str) -> &'a str { r#\"raw \"q\" \"#; \"s\\\"t\" }\n/* a /* nested */ comment */ let é = 'é';\n";
    let l = lex(text);
    assert_eq!(l.code.len(), text.len());
    assert_eq!(l.bare.len(), text.len());
    let strings: Vec<&str> = l.strings.iter().map(|r| &l.code[r.clone()]).collect();
    assert_eq!(strings, ["raw \"q\" ", "s\\\"t"]);
    assert!(!l.code.contains("not a string") && !l.code.contains("nested"));
    assert_eq!(l.line_of(text.find("fn f").unwrap()), 2);
}
