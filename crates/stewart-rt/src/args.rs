//! Command-line arguments of `stewart-rt` (a handful of flags: parsed by hand).

/// The usage text.
pub const USAGE: &str = "\
stewart-rt: the supervised controller at a fixed rate against the simulated machine

usage: stewart-rt [--rate HZ] [--seconds S] [--estimator paper|momentum|kalman]
                  [--scenario FILE.toml|FILE.json] [--platform FILE.toml]
                  [--fifo PRIORITY] [--mlock] [--json FILE]

  --rate HZ        control rate, Hz (default 1000; 1-20000)
  --seconds S      length of the run, s (default 10)
  --estimator M    the controller's estimator (default paper)
  --scenario FILE  run this scenario instead of the built-in paper scenario: its period,
                   duration, estimator, faults and all (a TOML scenario as `stewart simulate`
                   reads it, without CSV references; or its JSON); not with --rate, --seconds
                   or --estimator
  --platform FILE  platform file (default: the scenario's `platform`, relative to the
                   scenario file, else the shipped reference platform)
  --fifo P         run under SCHED_FIFO at priority P (1-99; needs CAP_SYS_NICE)
  --mlock          lock all memory (mlockall; needs CAP_IPC_LOCK or a high memlock limit)
  --json FILE      write the summaries and histograms as JSON
";

/// Parsed arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct Args {
    pub rate_hz: f64,
    pub seconds: f64,
    pub estimator: String,
    pub platform: Option<String>,
    pub scenario: Option<String>,
    pub fifo_priority: Option<i32>,
    pub mlock: bool,
    pub json: Option<String>,
}

impl Args {
    /// `Ok(None)` for `--help`; errors name the flag and the rule.
    pub fn parse(mut it: impl Iterator<Item = String>) -> Result<Option<Self>, String> {
        let mut a = Args {
            rate_hz: 1000.0,
            seconds: 10.0,
            estimator: "paper".into(),
            platform: None,
            scenario: None,
            fifo_priority: None,
            mlock: false,
            json: None,
        };
        let mut timing_flags = false;
        while let Some(flag) = it.next() {
            timing_flags |= matches!(flag.as_str(), "--rate" | "--seconds" | "--estimator");
            let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
            match flag.as_str() {
                "-h" | "--help" => return Ok(None),
                "--rate" => a.rate_hz = number(&value("--rate")?, "--rate")?,
                "--seconds" => a.seconds = number(&value("--seconds")?, "--seconds")?,
                "--estimator" => a.estimator = value("--estimator")?,
                "--platform" => a.platform = Some(value("--platform")?),
                "--scenario" => a.scenario = Some(value("--scenario")?),
                "--fifo" => {
                    let v = value("--fifo")?;
                    let p: i32 = v
                        .parse()
                        .map_err(|_| format!("--fifo: {v:?} is not an integer"))?;
                    if !(1..=99).contains(&p) {
                        return Err(format!("--fifo: {p} is outside 1-99"));
                    }
                    a.fifo_priority = Some(p);
                }
                "--mlock" => a.mlock = true,
                "--json" => a.json = Some(value("--json")?),
                other => return Err(format!("unknown argument {other:?}")),
            }
        }
        if a.scenario.is_some() && timing_flags {
            return Err(
                "--scenario sets the period, duration and estimator: drop --rate, --seconds and --estimator"
                    .into(),
            );
        }
        if !(a.rate_hz >= 1.0 && a.rate_hz <= 20_000.0) {
            return Err(format!("--rate: {} is outside 1-20000 Hz", a.rate_hz));
        }
        if !(a.seconds > 0.0 && a.seconds <= 86_400.0) {
            return Err(format!("--seconds: {} must be in (0, 86400]", a.seconds));
        }
        if !["paper", "momentum", "kalman"].contains(&a.estimator.as_str()) {
            return Err(format!(
                "--estimator: {:?} is not paper, momentum or kalman",
                a.estimator
            ));
        }
        Ok(Some(a))
    }
}

fn number(v: &str, flag: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or(format!("{flag}: {v:?} is not a finite number"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Option<Args>, String> {
        Args::parse(s.split_whitespace().map(String::from))
    }

    #[test]
    fn flags_parse_and_bad_ones_are_named() {
        let a = parse("--rate 8000 --seconds 2 --estimator kalman --fifo 80 --mlock")
            .unwrap()
            .unwrap();
        assert_eq!(
            (a.rate_hz, a.seconds, a.fifo_priority, a.mlock),
            (8000.0, 2.0, Some(80), true)
        );
        assert_eq!(parse("--help").unwrap(), None);
        assert_eq!(
            parse("--scenario s.toml")
                .unwrap()
                .unwrap()
                .scenario
                .as_deref(),
            Some("s.toml")
        );
        for (bad, word) in [
            ("--rate 0", "--rate"),
            ("--rate nan", "--rate"),
            ("--seconds", "needs a value"),
            ("--fifo 100", "--fifo"),
            ("--estimator magic", "--estimator"),
            ("--frobnicate", "unknown"),
            ("--scenario s.toml --rate 8000", "drop --rate"),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains(word), "{bad}: {e}");
        }
    }
}
