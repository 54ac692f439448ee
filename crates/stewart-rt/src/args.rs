//! Command-line arguments of `stewart-rt` (a handful of flags: parsed by hand).

/// The usage text.
pub const USAGE: &str = "\
stewart-rt: the supervised controller at a fixed rate against the simulated machine

usage: stewart-rt [--rate HZ] [--seconds S] [--estimator paper|momentum|kalman]
                  [--scenario FILE.toml|FILE.json] [--platform FILE.toml]
                  [--fifo PRIORITY] [--mlock] [--json FILE]
       stewart-rt --ethercat IFACE --scenario FILE [--platform FILE.toml]
                  [--rated-current A] [--offsets L1,L2,L3,L4,L5,L6] [--fifo P] [--mlock]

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
  --json FILE      write the summaries and histograms as JSON (not with --ethercat)
  --ethercat IFACE the scenario's supervised loop on six CiA 402 drives on EtherCAT at
                   network interface IFACE (needs the `ethercat` feature and raw sockets:
                   root or CAP_NET_RAW; docs/machine.md, section EtherCAT); needs --scenario
  --rated-current A  with --ethercat: the motors' rated current (default: read from 0x6075)
  --offsets L,..   with --ethercat: each leg's length at position count 0, m, six values
                   (default: legs.min_length)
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
    pub ethercat: Option<String>,
    pub rated_current: Option<f64>,
    pub offsets: Option<[f64; 6]>,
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
            ethercat: None,
            rated_current: None,
            offsets: None,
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
                "--ethercat" => a.ethercat = Some(value("--ethercat")?),
                "--rated-current" => {
                    let v = number(&value("--rated-current")?, "--rated-current")?;
                    if v <= 0.0 {
                        return Err(format!("--rated-current: {v} must be > 0 (A)"));
                    }
                    a.rated_current = Some(v);
                }
                "--offsets" => a.offsets = Some(offsets(&value("--offsets")?)?),
                other => return Err(format!("unknown argument {other:?}")),
            }
        }
        if a.scenario.is_some() && timing_flags {
            return Err(
                "--scenario sets the period, duration and estimator: drop --rate, --seconds and --estimator"
                    .into(),
            );
        }
        if a.ethercat.is_some() {
            if !cfg!(feature = "ethercat") {
                return Err(
                    "--ethercat: stewart-rt was built without the `ethercat` feature \
                     (cargo build --release -p stewart-rt --features ethercat)"
                        .into(),
                );
            }
            if a.scenario.is_none() {
                return Err(
                    "--ethercat needs --scenario (the reference, period and sections)".into(),
                );
            }
            if a.json.is_some() {
                return Err("--json is not written with --ethercat".into());
            }
        } else if a.rated_current.is_some() || a.offsets.is_some() {
            return Err("--rated-current and --offsets go with --ethercat".into());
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

/// Six comma-separated finite lengths, m.
fn offsets(v: &str) -> Result<[f64; 6], String> {
    let parts: Vec<&str> = v.split(',').collect();
    if parts.len() != 6 {
        return Err(format!(
            "--offsets: {v:?} is not six comma-separated lengths (m)"
        ));
    }
    let mut out = [0.0; 6];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = number(p.trim(), "--offsets")?;
    }
    Ok(out)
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
            ("--offsets 1,1,1,1,1,1", "--ethercat"),
            ("--rated-current 10", "--ethercat"),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains(word), "{bad}: {e}");
        }
    }
}

#[cfg(test)]
mod ethercat_tests {
    use super::*;

    fn parse(s: &str) -> Result<Option<Args>, String> {
        Args::parse(s.split_whitespace().map(String::from))
    }

    #[cfg(feature = "ethercat")]
    #[test]
    fn the_ethercat_flags_parse_and_need_a_scenario() {
        let a =
            parse("--ethercat eth0 --scenario s.toml --rated-current 9.5 --offsets 1,1,1,1,1,1.25")
                .unwrap()
                .unwrap();
        assert_eq!(a.ethercat.as_deref(), Some("eth0"));
        assert_eq!(a.rated_current, Some(9.5));
        assert_eq!(a.offsets, Some([1.0, 1.0, 1.0, 1.0, 1.0, 1.25]));
        for (bad, word) in [
            ("--ethercat eth0", "needs --scenario"),
            ("--ethercat eth0 --scenario s.toml --json x.json", "--json"),
            ("--ethercat eth0 --scenario s.toml --rated-current 0", "> 0"),
            (
                "--ethercat eth0 --scenario s.toml --offsets 1,1,1,1,1",
                "six",
            ),
            (
                "--ethercat eth0 --scenario s.toml --offsets 1,1,1,1,1,x",
                "finite",
            ),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains(word), "{bad}: {e}");
        }
    }

    #[cfg(not(feature = "ethercat"))]
    #[test]
    fn without_the_feature_ethercat_is_refused_naming_it() {
        let e = parse("--ethercat eth0 --scenario s.toml").unwrap_err();
        assert!(e.contains("`ethercat` feature"), "{e}");
    }
}
