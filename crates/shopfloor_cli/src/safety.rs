//! Parsing `--safety` specs: `off`, `oracle`, `detector:PATH`.

use shopfloor_core::scenario::SafetyMode;

use crate::BadInput;

/// The safety arbiter named on the command line (replaces the scenario's `safety.mode`).
#[derive(Debug, Clone, PartialEq)]
pub struct SafetySpec(pub SafetyMode);

impl std::str::FromStr for SafetySpec {
    type Err = BadInput;
    fn from_str(s: &str) -> Result<Self, BadInput> {
        match s {
            "off" => Ok(SafetySpec(SafetyMode::Off)),
            "oracle" => Ok(SafetySpec(SafetyMode::Oracle)),
            _ => match s.strip_prefix("detector:") {
                Some(p) if !p.is_empty() => Ok(SafetySpec(SafetyMode::Detector(p.to_string()))),
                _ => Err(BadInput(format!(
                    "unknown safety setting `{s}`: expected off, oracle or detector:PATH"
                ))),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_settings() {
        assert_eq!("off".parse::<SafetySpec>().unwrap().0, SafetyMode::Off);
        assert_eq!(
            "oracle".parse::<SafetySpec>().unwrap().0,
            SafetyMode::Oracle
        );
        assert_eq!(
            "detector:assets/detector.safetensors"
                .parse::<SafetySpec>()
                .unwrap()
                .0,
            SafetyMode::Detector("assets/detector.safetensors".into())
        );
        assert!("detector:".parse::<SafetySpec>().is_err());
        assert!("on".parse::<SafetySpec>().is_err());
    }
}
