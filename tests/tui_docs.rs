//! The key tables of the docs against the console's key map (`tui::keys::KEYMAP`): the table in
//! `docs/tui.md` is exactly the one the map generates, and every key the README lists exists
//! in the map with the meaning the README gives it.

use swinglab::tui::keys::{self, Ctx, KEYMAP};

fn read(rel: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn docs_key_table_is_the_key_map() {
    let doc = read("docs/tui.md");
    let (begin, end) = ("<!-- keys:begin -->\n", "<!-- keys:end -->");
    let a = doc
        .find(begin)
        .expect("docs/tui.md has a `keys:begin` marker")
        + begin.len();
    let b = doc.find(end).expect("docs/tui.md has a `keys:end` marker");
    let table = &doc[a..b];
    let expected = keys::markdown_table();
    assert!(
        table == expected,
        "docs/tui.md's key table differs from the key map; it should read:\n{expected}"
    );
}

/// `| key | what |` rows of the README's "Console keys" table.
fn readme_rows() -> Vec<(String, String)> {
    let readme = read("README.md");
    let start = readme
        .find("## Console keys")
        .expect("README has a `## Console keys` section");
    readme[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").map(str::trim).collect();
            (
                cells[0].trim_matches('`').to_string(),
                cells.get(1).copied().unwrap_or("").to_string(),
            )
        })
        .collect()
}

#[test]
fn readme_keys_exist_in_the_key_map() {
    let rows = readme_rows();
    assert!(rows.len() >= 8, "{rows:?}");
    for (key, what) in &rows {
        // `s` (hitter) / `s` (pitcher): the view is named in the text
        let b = KEYMAP
            .iter()
            .filter(|b| b.key == key.as_str())
            .find(|b| {
                let view = match b.ctx {
                    Ctx::Hitter => "hitter",
                    Ctx::Pitcher => "pitcher",
                    Ctx::Picker => "picker",
                    Ctx::Review => "review",
                    Ctx::Log => "log",
                    Ctx::Global => "",
                };
                what.contains(view)
            })
            .unwrap_or_else(|| panic!("README key `{key}` ({what}) is not in the key map"));
        // the README's words for it are the first words of the map's help
        let first = b.help.split([':', '(', ',']).next().unwrap_or("").trim();
        assert!(
            what.contains(first),
            "README says `{key}`: {what}; the key map says: {}",
            b.help
        );
    }
    // and the essential keys are all in the README
    for k in ["?", "q", "x / Esc", "Tab", "P", "L", ":"] {
        assert!(rows.iter().any(|(key, _)| key == k), "README lacks `{k}`");
    }
}
