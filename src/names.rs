//! The one spelling of each named setting (observation mode, attention,
//! policy, learner): [`named_setting!`] gives an enum with `ALL` and
//! `name()` its `Display` and `FromStr`, so the CLI, the run files and the
//! Python package parse a name in one place.

/// A name that is none of a setting's spellings.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} `{found}`: expected one of {}", expected.join(", "))]
pub struct UnknownName {
    /// The setting, e.g. `obs`.
    pub what: &'static str,
    /// The name given.
    pub found: String,
    /// Every valid name.
    pub expected: Vec<&'static str>,
}

/// The value of `all` whose `name` is `s`.
pub fn parse<T: Copy>(s: &str, all: &[T], name: fn(T) -> &'static str, what: &'static str) -> Result<T, UnknownName> {
    all.iter().copied().find(|&v| name(v) == s).ok_or_else(|| UnknownName {
        what,
        found: s.to_string(),
        expected: all.iter().map(|&v| name(v)).collect(),
    })
}

/// `Display` and `FromStr` for an enum with `const ALL: [Self; N]` and
/// `fn name(self) -> &'static str`; `$what` names the setting in errors.
macro_rules! named_setting {
    ($t:ty, $what:literal) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $t {
            type Err = $crate::names::UnknownName;

            fn from_str(s: &str) -> Result<Self, Self::Err> {
                $crate::names::parse(s, &<$t>::ALL, <$t>::name, $what)
            }
        }
    };
}
pub(crate) use named_setting;

#[cfg(test)]
mod tests {
    use crate::env::ObsMode;
    use crate::learn::LearnerKind;
    use crate::servo::Attention;
    use crate::train::Policy;

    #[test]
    fn every_name_parses_back_and_an_unknown_one_lists_them_all() {
        for m in ObsMode::ALL {
            assert_eq!(m.to_string().parse::<ObsMode>(), Ok(m));
        }
        for a in Attention::ALL {
            assert_eq!(a.to_string().parse::<Attention>(), Ok(a));
        }
        for p in Policy::ALL {
            assert_eq!(p.to_string().parse::<Policy>(), Ok(p));
        }
        for l in LearnerKind::ALL {
            assert_eq!(l.to_string().parse::<LearnerKind>(), Ok(l));
        }
        let e = "true".parse::<Attention>().unwrap_err().to_string();
        assert_eq!(e, "attention `true`: expected one of on, off");
        let e = "Image".parse::<ObsMode>().unwrap_err().to_string();
        assert_eq!(e, "obs `Image`: expected one of image, image-cpu, oracle, oracle-mask");
    }
}
