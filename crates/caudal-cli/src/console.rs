//! The operator console of `caudal run --console` (issue 15): a terminal screen (ratatui over
//! crossterm) with the gait's setpoints, the mode, the loop's statistics, the servos' currents
//! and temperatures, the twin's speed and heading, and the key bindings. Keys (the table
//! [`KEYS`], docs/runtime.md) and, with the cargo feature `gamepad`, a game controller (gilrs)
//! send [`Action`]s to the loop over a channel; the screen is drawn from the [`Status`] the loop
//! publishes. The console runs on its own thread, so a slow terminal never delays the loop.
//! The terminal is restored when the console ends, on an error and on a panic.

use crate::operator::{Action, Status};
use crate::UserError;
use anyhow::Result;
use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use ratatui::backend::CrosstermBackend;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph};
use ratatui::{Frame, Terminal};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex, Once};
use std::time::Duration;

/// A key of the bindings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A character (letters in either case).
    Char(char),
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left.
    Left,
    /// Arrow right.
    Right,
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
    /// Tab.
    Tab,
    /// Escape.
    Esc,
    /// Control-C (raw mode takes the terminal's interrupt away, so it quits here).
    CtrlC,
}

impl Key {
    /// As shown on the screen and in docs/runtime.md.
    pub fn label(self) -> String {
        match self {
            Key::Char(' ') => "Space".into(),
            Key::Char(c) => c.to_ascii_uppercase().to_string(),
            Key::Up => "↑".into(),
            Key::Down => "↓".into(),
            Key::Left => "←".into(),
            Key::Right => "→".into(),
            Key::PageUp => "PgUp".into(),
            Key::PageDown => "PgDn".into(),
            Key::Tab => "Tab".into(),
            Key::Esc => "Esc".into(),
            Key::CtrlC => "Ctrl-C".into(),
        }
    }
}

/// The key bindings: the only table the keys are looked up in (docs/runtime.md has a copy).
pub const KEYS: &[(Action, &[Key])] = &[
    (Action::Forward, &[Key::Up, Key::Char('w')]),
    (Action::Stop, &[Key::Down, Key::Char('s'), Key::Char(' ')]),
    (Action::TurnLeft, &[Key::Left, Key::Char('a')]),
    (Action::TurnRight, &[Key::Right, Key::Char('d')]),
    (Action::Straight, &[Key::Char('x')]),
    (
        Action::FrequencyUp,
        &[Key::Char('+'), Key::Char('='), Key::PageUp],
    ),
    (
        Action::FrequencyDown,
        &[Key::Char('-'), Key::Char('_'), Key::PageDown],
    ),
    (Action::AmplitudeUp, &[Key::Char(']')]),
    (Action::AmplitudeDown, &[Key::Char('[')]),
    (Action::StiffnessUp, &[Key::Char('.'), Key::Char('>')]),
    (Action::StiffnessDown, &[Key::Char(','), Key::Char('<')]),
    (Action::ToggleMode, &[Key::Char('m'), Key::Tab]),
    (Action::Quit, &[Key::Char('q'), Key::Esc, Key::CtrlC]),
];

/// The binding's key of a terminal key event, if it is one.
fn key_of(k: &KeyEvent) -> Option<Key> {
    let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
    Some(match k.code {
        KeyCode::Char('c') | KeyCode::Char('C') if ctrl => Key::CtrlC,
        _ if ctrl => return None,
        KeyCode::Char(c) => Key::Char(c.to_ascii_lowercase()),
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Left => Key::Left,
        KeyCode::Right => Key::Right,
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        KeyCode::Tab => Key::Tab,
        KeyCode::Esc => Key::Esc,
        _ => return None,
    })
}

/// The action bound to a key press, if any.
pub fn action_for_key(k: &KeyEvent) -> Option<Action> {
    if k.kind == KeyEventKind::Release {
        return None;
    }
    let key = key_of(k)?;
    KEYS.iter()
        .find(|(_, keys)| keys.contains(&key))
        .map(|(a, _)| *a)
}

/// What an action does, for the help panel.
fn help(a: Action) -> &'static str {
    match a {
        Action::Forward => "swim",
        Action::Stop => "stop",
        Action::TurnLeft => "left",
        Action::TurnRight => "right",
        Action::Straight => "straight",
        Action::FrequencyUp => "freq +",
        Action::FrequencyDown => "freq −",
        Action::AmplitudeUp => "ampl +",
        Action::AmplitudeDown => "ampl −",
        Action::StiffnessUp => "stiffer",
        Action::StiffnessDown => "softer",
        Action::ToggleMode => "mode",
        Action::Quit => "quit",
    }
}

fn row<'a>(name: &'a str, value: String) -> Line<'a> {
    Line::from(vec![
        Span::styled(
            format!("{name:<10}"),
            Style::new().add_modifier(Modifier::DIM),
        ),
        Span::raw(value),
    ])
}

/// Draw the console from a status snapshot.
pub fn draw(f: &mut Frame, s: &Status) {
    let sp = &s.setpoint;
    let servo_rows = s.servos.len().max(1) as u16 + 2;
    let [title, top, servos, keys, last] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(9),
        Constraint::Length(servo_rows),
        Constraint::Length(6),
        Constraint::Min(1),
    ])
    .areas(f.area());
    f.render_widget(
        Paragraph::new(Line::from(vec![
            Span::styled(
                " caudal run ",
                Style::new().add_modifier(Modifier::REVERSED),
            ),
            Span::raw(format!(
                " {} · {} · t {:.2} / {:.2} s · {} Hz · {} actions",
                s.robot, s.target, s.t_s, s.duration_s, s.rate_hz, s.actions
            )),
        ])),
        title,
    );
    let [gait, stats] = Layout::horizontal([Constraint::Percentage(50); 2]).areas(top);
    let deg = f64::to_degrees;
    let b = sp.bias;
    let turning = if b > 1e-9 {
        "left"
    } else if b < -1e-9 {
        "right"
    } else {
        "straight"
    };
    let (flo, fhi) = sp.bounds.frequency;
    let gait_lines = vec![
        row(
            "state",
            if sp.running {
                "swimming".into()
            } else {
                "stopped (amplitude → 0)".into()
            },
        ),
        row(
            "amplitude",
            format!(
                "{:.1}° (0 … {:.0}°)",
                deg(sp.amplitude),
                deg(sp.bounds.amplitude_max)
            ),
        ),
        row(
            "frequency",
            format!("{:.2} Hz ({flo:.2} … {fhi:.2})", sp.frequency),
        ),
        row("phase lag", format!("{:.1}°", deg(sp.phase_lag))),
        row(
            "bias",
            if sp.bounds.bias_max > 0.0 {
                format!(
                    "{:+.1}° (±{:.0}°) {turning}",
                    deg(b),
                    deg(sp.bounds.bias_max)
                )
            } else {
                "n/a (no bias joint)".into()
            },
        ),
        row(
            "L_s",
            sp.free_length.map_or("n/a on this robot".into(), |l| {
                format!(
                    "{:.1} mm ({:.0} … {:.0})",
                    l.value_m * 1e3,
                    l.min_m * 1e3,
                    l.max_m * 1e3
                )
            }),
        ),
        row(
            "mode",
            sp.mode
                .map_or("n/a on this robot".into(), |m| m.name().to_string()),
        ),
    ];
    f.render_widget(
        Paragraph::new(gait_lines).block(Block::bordered().title(" Gait ")),
        gait,
    );
    let planned = (s.duration_s * s.rate_hz).round();
    let stat_lines = vec![
        row("cycles", format!("{} / {planned}", s.cycles)),
        row("misses", s.misses.to_string()),
        row(
            "jitter",
            format!(
                "{:.3} ms (mean {:.3}, max {:.3})",
                s.jitter_ms, s.jitter_mean_ms, s.jitter_max_ms
            ),
        ),
        row("clipped", s.clipped.to_string()),
        row("watchdog", s.watchdog_trips.to_string()),
        row(
            "speed",
            s.speed_m_s
                .map_or("— (no pose)".into(), |v| format!("{v:.3} m/s")),
        ),
        row(
            "heading",
            s.heading_deg
                .map_or("— (no pose)".into(), |h| format!("{h:+.1}°")),
        ),
    ];
    f.render_widget(
        Paragraph::new(stat_lines).block(Block::bordered().title(" Loop ")),
        stats,
    );
    let servo_lines: Vec<Line> = if s.servos.is_empty() {
        vec![Line::raw("no reading yet")]
    } else {
        s.servos
            .iter()
            .enumerate()
            .map(|(k, v)| {
                Line::raw(format!(
                    "servo {}  angle {:+7.1}°  current {:6.3} A  temperature {:5.1} °C",
                    k + 1,
                    v.angle_deg,
                    v.current_a,
                    v.temperature_c
                ))
            })
            .collect()
    };
    f.render_widget(
        Paragraph::new(servo_lines).block(Block::bordered().title(" Servos ")),
        servos,
    );
    draw_keys(f, keys, s);
    f.render_widget(
        Paragraph::new(format!(
            " last: {}",
            s.last_action.as_deref().unwrap_or("none yet")
        )),
        last,
    );
}

fn draw_keys(f: &mut Frame, area: Rect, s: &Status) {
    let cells: Vec<String> = KEYS
        .iter()
        .map(|(a, keys)| {
            let k: Vec<String> = keys.iter().map(|k| k.label()).collect();
            format!("{} {}", k.join("/"), help(*a))
        })
        .collect();
    let per_line = 4;
    let lines: Vec<Line> = cells
        .chunks(per_line)
        .map(|c| {
            Line::raw(
                c.iter()
                    .map(|x| format!("{x:<20}"))
                    .collect::<String>()
                    .trim_end()
                    .to_string(),
            )
        })
        .collect();
    let title = match &s.gamepad {
        Some(name) => format!(" Keys (game controller: {name}) "),
        None => " Keys ".to_string(),
    };
    f.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(title)),
        area,
    );
}

/// The terminal is in raw mode on the alternate screen.
static ACTIVE: AtomicBool = AtomicBool::new(false);
static HOOK: Once = Once::new();

/// Leave raw mode and the alternate screen (once; harmless when not entered).
fn restore() {
    if ACTIVE.swap(false, Ordering::SeqCst) {
        let _ = crossterm::terminal::disable_raw_mode();
        let _ = crossterm::execute!(
            std::io::stdout(),
            crossterm::terminal::LeaveAlternateScreen,
            crossterm::cursor::Show
        );
    }
}

/// Restores the terminal when dropped (the console thread's end, an error or a panic).
struct Restore;

impl Drop for Restore {
    fn drop(&mut self) {
        restore();
    }
}

/// A running console.
pub struct Console {
    thread: std::thread::JoinHandle<Result<()>>,
}

impl Console {
    /// Take over the terminal and start the console's thread: it draws `status` and sends the
    /// operator's actions on `tx`. Refused when stdin or stdout is not a terminal.
    pub fn spawn(status: Arc<Mutex<Status>>, tx: Sender<Action>) -> Result<Self> {
        if !(std::io::stdin().is_terminal() && std::io::stdout().is_terminal()) {
            return Err(UserError(
                "--console needs a terminal (TTY) on stdin and stdout; use --script FILE for a run without one".into(),
            )
            .into());
        }
        HOOK.call_once(|| {
            // A panic anywhere restores the terminal before its message is printed.
            let previous = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                restore();
                previous(info);
            }));
        });
        ACTIVE.store(true, Ordering::SeqCst);
        let guard = Restore;
        crossterm::terminal::enable_raw_mode()?;
        crossterm::execute!(
            std::io::stdout(),
            crossterm::terminal::EnterAlternateScreen,
            crossterm::cursor::Hide
        )?;
        let terminal = Terminal::new(CrosstermBackend::new(std::io::stdout()))?;
        let thread = std::thread::Builder::new()
            .name("caudal-console".into())
            .spawn(move || {
                let _guard = guard;
                run(terminal, &status, &tx)
            })?;
        Ok(Self { thread })
    }

    /// Wait for the console to end (the loop has marked the status finished); the terminal is
    /// restored.
    pub fn join(self) -> Result<()> {
        let r = match self.thread.join() {
            Ok(r) => r,
            Err(_) => Err(anyhow::anyhow!("the console's thread panicked")),
        };
        restore();
        r
    }
}

/// The console's loop: draw, read keys (and the game controller), until the run ends.
fn run(
    mut terminal: Terminal<CrosstermBackend<std::io::Stdout>>,
    status: &Mutex<Status>,
    tx: &Sender<Action>,
) -> Result<()> {
    #[cfg(feature = "gamepad")]
    let mut pad = gamepad::Pad::open();
    loop {
        let snap = match status.lock() {
            Ok(s) => s.clone(),
            Err(_) => break,
        };
        if snap.finished {
            break;
        }
        terminal.draw(|f| draw(f, &snap))?;
        if event::poll(Duration::from_millis(50))? {
            if let Event::Key(k) = event::read()? {
                if let Some(a) = action_for_key(&k) {
                    if tx.send(a).is_err() {
                        break;
                    }
                }
            }
        }
        #[cfg(feature = "gamepad")]
        if let Some(p) = &mut pad {
            for a in p.actions() {
                if tx.send(a).is_err() {
                    return Ok(());
                }
            }
            if let Ok(mut s) = status.lock() {
                s.gamepad = p.name();
            }
        }
    }
    Ok(())
}

/// Game controllers (cargo feature `gamepad`): the same actions as the keys.
#[cfg(feature = "gamepad")]
pub mod gamepad {
    use crate::operator::Action;
    use gilrs::{Button, EventType, Gilrs};

    /// The buttons' actions (docs/runtime.md has a copy).
    pub fn action_for_button(b: Button) -> Option<Action> {
        Some(match b {
            Button::South => Action::Forward,
            Button::East => Action::Stop,
            Button::West => Action::Straight,
            Button::North => Action::ToggleMode,
            Button::DPadLeft => Action::TurnLeft,
            Button::DPadRight => Action::TurnRight,
            Button::DPadUp => Action::FrequencyUp,
            Button::DPadDown => Action::FrequencyDown,
            Button::RightTrigger => Action::AmplitudeUp,
            Button::LeftTrigger => Action::AmplitudeDown,
            Button::RightTrigger2 => Action::StiffnessUp,
            Button::LeftTrigger2 => Action::StiffnessDown,
            Button::Select => Action::Quit,
            _ => return None,
        })
    }

    /// The game controllers, read without blocking.
    pub struct Pad {
        gilrs: Gilrs,
    }

    impl Pad {
        /// Open the controllers; `None` when the system has no support (the keys remain).
        pub fn open() -> Option<Self> {
            Gilrs::new().ok().map(|gilrs| Self { gilrs })
        }

        /// Actions of the buttons pressed since the last call.
        pub fn actions(&mut self) -> Vec<Action> {
            let mut out = Vec::new();
            while let Some(e) = self.gilrs.next_event() {
                if let EventType::ButtonPressed(b, _) = e.event {
                    out.extend(action_for_button(b));
                }
            }
            out
        }

        /// Name of the first connected controller.
        pub fn name(&self) -> Option<String> {
            self.gilrs
                .gamepads()
                .next()
                .map(|(_, g)| g.name().to_string())
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn every_action_has_a_button_and_no_button_two() {
            let buttons = [
                Button::South,
                Button::East,
                Button::West,
                Button::North,
                Button::DPadLeft,
                Button::DPadRight,
                Button::DPadUp,
                Button::DPadDown,
                Button::RightTrigger,
                Button::LeftTrigger,
                Button::RightTrigger2,
                Button::LeftTrigger2,
                Button::Select,
            ];
            let got: Vec<Action> = buttons
                .iter()
                .filter_map(|b| action_for_button(*b))
                .collect();
            for a in Action::ALL {
                assert_eq!(got.iter().filter(|x| **x == a).count(), 1, "{a:?}");
            }
            assert_eq!(action_for_button(Button::Start), None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::{GaitSetpoint, ServoStatus};
    use ratatui::backend::TestBackend;

    fn press(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn the_key_table_maps_each_key_to_its_action() {
        let cases = [
            (KeyCode::Up, Action::Forward),
            (KeyCode::Char('w'), Action::Forward),
            (KeyCode::Char('W'), Action::Forward),
            (KeyCode::Down, Action::Stop),
            (KeyCode::Char(' '), Action::Stop),
            (KeyCode::Left, Action::TurnLeft),
            (KeyCode::Char('a'), Action::TurnLeft),
            (KeyCode::Right, Action::TurnRight),
            (KeyCode::Char('D'), Action::TurnRight),
            (KeyCode::Char('x'), Action::Straight),
            (KeyCode::Char('+'), Action::FrequencyUp),
            (KeyCode::PageUp, Action::FrequencyUp),
            (KeyCode::Char('-'), Action::FrequencyDown),
            (KeyCode::Char(']'), Action::AmplitudeUp),
            (KeyCode::Char('['), Action::AmplitudeDown),
            (KeyCode::Char('.'), Action::StiffnessUp),
            (KeyCode::Char(','), Action::StiffnessDown),
            (KeyCode::Char('m'), Action::ToggleMode),
            (KeyCode::Tab, Action::ToggleMode),
            (KeyCode::Char('q'), Action::Quit),
            (KeyCode::Esc, Action::Quit),
        ];
        for (code, want) in cases {
            assert_eq!(action_for_key(&press(code)), Some(want), "{code:?}");
        }
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(action_for_key(&ctrl_c), Some(Action::Quit));
        // Unbound keys, other control chords and releases do nothing.
        assert_eq!(action_for_key(&press(KeyCode::Char('z'))), None);
        assert_eq!(action_for_key(&press(KeyCode::Char('c'))), None);
        let ctrl_w = KeyEvent::new(KeyCode::Char('w'), KeyModifiers::CONTROL);
        assert_eq!(action_for_key(&ctrl_w), None);
        let mut up = press(KeyCode::Up);
        up.kind = KeyEventKind::Release;
        assert_eq!(action_for_key(&up), None);
    }

    #[test]
    fn every_action_has_a_key_and_no_key_two_actions() {
        for a in Action::ALL {
            assert!(KEYS.iter().any(|(b, k)| *b == a && !k.is_empty()), "{a:?}");
        }
        let all: Vec<Key> = KEYS.iter().flat_map(|(_, k)| k.iter().copied()).collect();
        for (i, k) in all.iter().enumerate() {
            assert!(!all[i + 1..].contains(k), "{k:?} is bound twice");
        }
    }

    #[test]
    fn the_docs_table_lists_the_bindings() {
        let docs = include_str!("../../../docs/runtime.md");
        for (a, keys) in KEYS {
            let labels: Vec<String> = keys.iter().map(|k| format!("`{}`", k.label())).collect();
            let row = format!("| `{}` | {} |", a.name(), labels.join(" "));
            assert!(docs.contains(&row), "docs/runtime.md lacks the row {row}");
        }
    }

    fn text(t: &Terminal<TestBackend>) -> String {
        let b = t.backend().buffer();
        let w = b.area.width as usize;
        let cells: Vec<&str> = b.content().iter().map(|c| c.symbol()).collect();
        cells
            .chunks(w)
            .map(|r| r.concat())
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn the_console_shows_setpoints_stats_and_servos() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/tadpole-n3.toml");
        let robot = caudal_robots::load_robot(std::path::Path::new(root)).expect("loads");
        let file = caudal_robots::ServoJoints::of(&robot).expect("chain");
        let mut sp = GaitSetpoint::for_chain(&file, robot.gait());
        sp.apply(Action::FrequencyUp);
        sp.apply(Action::TurnLeft);
        let mut s = Status::new("tadpole-n3", "twin", 10.0, 100.0, sp);
        s.cycles = 321;
        s.misses = 2;
        s.clipped = 7;
        s.jitter_ms = 0.125;
        s.jitter_max_ms = 1.5;
        s.servos = vec![
            ServoStatus {
                angle_deg: 12.5,
                current_a: 0.345,
                temperature_c: 31.0,
            };
            4
        ];
        s.speed_m_s = Some(0.234);
        s.heading_deg = Some(-4.5);
        s.last_action = Some("t 1.00 s turn-left: bias +10.0°".into());
        let mut t = Terminal::new(TestBackend::new(100, 32)).expect("terminal");
        t.draw(|f| draw(f, &s)).expect("draws");
        let screen = text(&t);
        for want in [
            "tadpole-n3",
            "1.80 Hz",
            "30.0°",
            "90.0°",
            "+10.0° (±30°) left",
            "swimming",
            "321 / 1000",
            "0.125 ms",
            "max 1.500",
            "clipped   7",
            "0.234 m/s",
            "-4.5°",
            "servo 4",
            "0.345 A",
            "31.0 °C",
            "n/a on this robot",
            "+/=/PgUp freq +",
            "turn-left: bias +10.0°",
        ] {
            assert!(screen.contains(want), "no '{want}' in\n{screen}");
        }
        // Stopped, no pose (a servo bus).
        s.setpoint.apply(Action::Stop);
        s.speed_m_s = None;
        s.heading_deg = None;
        t.draw(|f| draw(f, &s)).expect("draws");
        let screen = text(&t);
        assert!(screen.contains("stopped"), "{screen}");
        assert!(screen.contains("— (no pose)"), "{screen}");
    }
}
