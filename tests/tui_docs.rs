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

/// docs/tui.md's review section against review mode: the live keys it says are refused are
/// (and the message it quotes is the console's), the keys it says work there are in review's
/// `?`, and it does not call the recorded KKT error and μ unrecorded.
#[test]
fn docs_review_section_matches_review_mode() {
    use ratatui::crossterm::event::{KeyCode, KeyEvent};
    use swinglab::tui::app::{App, Screen, Timeline};
    let doc = read("docs/tui.md");
    let start = doc
        .find("## Review mode")
        .expect("docs/tui.md has `## Review mode`");
    let section = &doc[start..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |i| i + 3)];
    let flat = section.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        !flat.contains("are not recorded") && flat.contains("recorded KKT error and μ"),
        "{flat}"
    );
    let rows = keys::help_rows(Ctx::Review);
    for k in ["E", "Tab", "L", "?", "q"] {
        assert!(flat.contains(&format!("`{k}`")), "docs name `{k}`");
        assert!(
            rows.iter().any(|(key, _)| *key == k),
            "review's ? lacks `{k}`"
        );
    }
    for c in ['s', 't', 'i', 'g', 'x', 'P', ':'] {
        assert!(flat.contains(&format!("`{c}`")), "docs name `{c}`");
        assert!(
            keys::refused_in_review(Ctx::Pitcher, &KeyEvent::from(KeyCode::Char(c))).is_some(),
            "`{c}` works in review, the docs say it is refused"
        );
    }
    let mut app = App {
        screen: Screen::Pitcher,
        review: Some(Timeline {
            steps: 2,
            ..Default::default()
        }),
        ..Default::default()
    };
    app.on_key(KeyEvent::from(KeyCode::Char('s')));
    let msg = app.message.expect("a message").1;
    assert!(
        flat.contains(&format!("``{msg}``")),
        "docs should quote: {msg}"
    );
}
