//! The live terminal view of `fly` and `watch` (ratatui): the fleet's rows in a table, the
//! plan hour and the latest phase changes below it, redrawn once a second. `q` or Ctrl-C stops
//! watching (the terminal is in raw mode, so Ctrl-C arrives as a key, not a signal).

use super::fleet_view::{COLUMNS, Row as FleetRow};
use ratatui::Frame;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyModifiers};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table, Wrap};
use std::time::Duration;

const WIDTHS: [u16; 10] = [14, 5, 12, 7, 5, 9, 8, 8, 26, 5];

/// Draw one frame: the table of `rows`, then `title` and the newest `log` lines.
pub fn draw(frame: &mut Frame, title: &str, rows: &[FleetRow], log: &[String]) {
    let area = frame.area();
    let table_h = u16::try_from(rows.len())
        .unwrap_or(u16::MAX)
        .saturating_add(3);
    let [top, bottom] =
        Layout::vertical([Constraint::Length(table_h), Constraint::Min(3)]).areas(area);
    let header = Row::new(COLUMNS.iter().map(|c| Cell::from(*c)))
        .style(Style::default().add_modifier(Modifier::BOLD));
    let body = rows.iter().map(|r| {
        let style = if r.alerts.is_empty() {
            Style::default()
        } else {
            Style::default().fg(Color::Yellow)
        };
        Row::new(r.cells.iter().map(|c| Cell::from(c.clone()))).style(style)
    });
    let mut widths: Vec<Constraint> = WIDTHS.iter().map(|w| Constraint::Length(*w)).collect();
    widths.push(Constraint::Min(20));
    let table = Table::new(body, widths)
        .header(header)
        .block(Block::bordered().title(title.to_owned()));
    frame.render_widget(table, top);
    let keep = usize::from(bottom.height.saturating_sub(2));
    let recent: Vec<String> = log.iter().rev().take(keep).rev().cloned().collect();
    let text = Paragraph::new(recent.join("\n"))
        .wrap(Wrap { trim: false })
        .block(Block::bordered().title("events (q: stop watching)"));
    frame.render_widget(text, bottom);
}

/// Whether the operator asked to stop (q, Esc or Ctrl-C), without waiting.
pub fn quit_pressed() -> bool {
    while event::poll(Duration::ZERO).unwrap_or(false) {
        if let Ok(Event::Key(k)) = event::read() {
            let ctrl_c =
                k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
            if ctrl_c || matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    #[test]
    fn the_table_shows_every_vehicle_and_its_alerts() {
        let row = |id: &str, alert: &str| FleetRow {
            json: serde_json::Value::Null,
            line: String::new(),
            cells: vec![
                id.into(),
                "relay".into(),
                "flying".into(),
                "AUTO".into(),
                "ARMED".into(),
                "12/102".into(),
                "3.1".into(),
                "0.4".into(),
                "S1 61.0/50 km".into(),
                "0.3".into(),
                alert.into(),
            ],
            alerts: if alert.is_empty() {
                vec![]
            } else {
                vec![alert.into()]
            },
        };
        let rows = vec![
            row("P06-FY-2-1-R1", ""),
            row("P01-FY-2-1-R1", "relay out of range"),
        ];
        let mut term = Terminal::new(TestBackend::new(160, 12)).unwrap();
        term.draw(|f| draw(f, "plan 5.20 h", &rows, &["P01-FY-2-1-R1  flying".into()]))
            .unwrap();
        let text: String = term
            .backend()
            .buffer()
            .content()
            .iter()
            .map(|c| c.symbol())
            .collect();
        for want in [
            "P06-FY-2-1-R1",
            "P01-FY-2-1-R1",
            "relay out of range",
            "plan 5.20 h",
            "late min",
        ] {
            assert!(text.contains(want), "{want} missing from {text}");
        }
    }
}
