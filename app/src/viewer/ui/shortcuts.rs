//! The keys bound to the viewer's commands, read from egui's input each frame, and the
//! gestures the help window lists beside them.

use egui::{Key, KeyboardShortcut, Modifiers};

use crate::viewer::command::Command;
use crate::viewer::settings::CompareMode;

const fn key(k: Key) -> KeyboardShortcut {
    KeyboardShortcut::new(Modifiers::NONE, k)
}

const fn ctrl(k: Key) -> KeyboardShortcut {
    KeyboardShortcut::new(Modifiers::COMMAND, k)
}

/// The keyboard shortcut, if the command has one.
pub fn shortcut(command: &Command) -> Option<KeyboardShortcut> {
    Some(match command {
        Command::OpenFile => ctrl(Key::O),
        Command::ReloadScene => ctrl(Key::R),
        Command::SaveImage => ctrl(Key::S),
        Command::SaveView => KeyboardShortcut::new(
            Modifiers {
                shift: true,
                ..Modifiers::COMMAND
            },
            Key::S,
        ),
        Command::ExportValues => ctrl(Key::E),
        Command::FrameScene => key(Key::F),
        Command::SwapFilters => key(Key::X),
        Command::FlipAB => key(Key::T),
        Command::SetCompare(CompareMode::Split) => key(Key::V),
        Command::SetCompare(CompareMode::Difference) => key(Key::G),
        Command::RenderReference => key(Key::R),
        Command::ZoomFit => key(Key::Num0),
        Command::ZoomOneToOne => key(Key::Num1),
        Command::ZoomIn => key(Key::Plus),
        Command::ZoomOut => key(Key::Minus),
        Command::ToggleControls => key(Key::C),
        Command::ToggleHelp => key(Key::F1),
        Command::Rerender => key(Key::F5),
        Command::Quit => ctrl(Key::Q),
        _ => return None,
    })
}

/// The commands whose shortcut was pressed this frame (consuming the keys), plus `?` for
/// help. Text fields with focus keep their keys.
pub fn commands_from_input(ctx: &egui::Context) -> Vec<Command> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut out = Vec::new();
    // Longer chords first, so Ctrl+Shift+S is not also read as Ctrl+S.
    let mut listed = Command::listed();
    listed.sort_by_key(|c| {
        std::cmp::Reverse(shortcut(c).map_or(0, |s| {
            let m = s.modifiers;
            m.alt as u8 + m.ctrl as u8 + m.shift as u8 + m.command as u8 + m.mac_cmd as u8
        }))
    });
    ctx.input_mut(|i| {
        for c in listed {
            if let Some(s) = shortcut(&c)
                && i.consume_shortcut(&s)
            {
                out.push(c);
            }
        }
        if i.events
            .iter()
            .any(|e| matches!(e, egui::Event::Text(t) if t == "?"))
        {
            out.push(Command::ToggleHelp);
        }
    });
    out
}

/// The shortcuts that are not commands but gestures on the viewport, for the help window.
pub const GESTURES: &[(&str, &str)] = &[
    ("Left drag", "Orbit the camera around its target"),
    ("Middle drag / Shift + left drag", "Pan the camera"),
    ("Wheel", "Dolly towards or away from the target"),
    (
        "Right drag + W A S D / Q E",
        "Fly: look around, move forward, left, back, right, down, up",
    ),
    ("Ctrl + wheel", "Zoom the image around the cursor"),
    ("Ctrl + drag", "Pan the zoomed image"),
    ("Drag the split line", "Move the compare split"),
    ("Hold B", "Show B while held"),
    ("Drop a .gltf / .glb", "Open it"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_command_has_a_distinct_shortcut_and_help() {
        let listed = Command::listed();
        let mut seen = Vec::new();
        for c in &listed {
            let s = shortcut(c).unwrap_or_else(|| panic!("{} has no shortcut", c.name()));
            assert!(!seen.contains(&s), "{} reuses a shortcut", c.name());
            seen.push(s);
            assert!(!c.help().is_empty());
        }
    }
}
