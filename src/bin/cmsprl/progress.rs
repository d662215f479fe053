//! Progress of a long job on the terminal (a bar) or in a log (a line every 30 s).

/// A long job's progress: indicatif's bar (rate, ETA) on a terminal. indicatif draws nothing when
/// stderr is not a terminal, so a run under `nohup` or CI would log nothing; there it prints a plain
/// line every [`Progress::LINE_EVERY`] and one at the end instead.
pub enum Progress {
    Bar(indicatif::ProgressBar),
    Lines(ProgressLines),
}

pub struct ProgressLines {
    len: u64,
    unit: String,
    start: std::time::Instant,
    /// The first position reported and when: a resumed run starts part way, and its rate counts from here.
    first: Option<(u64, std::time::Instant)>,
    last_line: std::time::Instant,
    position: u64,
    message: String,
}

impl Progress {
    const LINE_EVERY: std::time::Duration = std::time::Duration::from_secs(30);

    pub fn new(len: u64, unit: &str) -> Result<Progress, Box<dyn std::error::Error>> {
        use std::io::IsTerminal;
        if !std::io::stderr().is_terminal() {
            let now = std::time::Instant::now();
            return Ok(Progress::Lines(ProgressLines {
                len,
                unit: unit.to_string(),
                start: now,
                first: None,
                last_line: now,
                position: 0,
                message: String::new(),
            }));
        }
        let bar = indicatif::ProgressBar::new(len);
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{per_sec}} ETA {{eta}} {{msg}}"
            ))?
            .progress_chars("=> "),
        );
        Ok(Progress::Bar(bar))
    }

    pub fn update(&mut self, position: u64, message: String) {
        match self {
            Progress::Bar(bar) => {
                bar.set_position(position);
                bar.set_message(message);
            }
            Progress::Lines(lines) => {
                let now = std::time::Instant::now();
                lines.first.get_or_insert((position, now));
                lines.position = position;
                lines.message = message;
                if now.duration_since(lines.last_line) >= Self::LINE_EVERY {
                    lines.last_line = now;
                    eprintln!("{}", lines.line(now));
                }
            }
        }
    }

    /// Where the job stands at its end, without a new message: a resumed run whose budget was
    /// already spent reports no episode, and would otherwise end its bar at 0.
    pub fn reached(&mut self, position: u64) {
        match self {
            Progress::Bar(bar) => bar.set_position(position),
            Progress::Lines(lines) => {
                lines.first.get_or_insert((position, std::time::Instant::now()));
                lines.position = position;
            }
        }
    }

    pub fn finish(&self) {
        match self {
            Progress::Bar(bar) => bar.finish(),
            Progress::Lines(lines) => eprintln!("{}", lines.line(std::time::Instant::now())),
        }
    }
}

impl ProgressLines {
    /// `[0:12:30] 12345/300000 steps (4.1 %) 33.2/s ETA 2:24:10 <message>`
    fn line(&self, now: std::time::Instant) -> String {
        let clock = |secs: f64| {
            let s = secs.max(0.0).round() as u64;
            format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
        };
        let percent = 100.0 * self.position as f64 / self.len.max(1) as f64;
        let (done_since, since) = self.first.unwrap_or((self.position, now));
        let seconds = now.duration_since(since).as_secs_f64();
        let rate = if seconds > 0.0 { self.position.saturating_sub(done_since) as f64 / seconds } else { 0.0 };
        let eta = if rate > 0.0 { clock(self.len.saturating_sub(self.position) as f64 / rate) } else { "?".into() };
        format!(
            "[{}] {}/{} {} ({percent:.1} %) {rate:.1}/s ETA {eta} {}",
            clock(now.duration_since(self.start).as_secs_f64()),
            self.position,
            self.len,
            self.unit,
            self.message
        )
    }
}
