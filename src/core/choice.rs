//! Settings with a fixed set of named values (a solver, a pixel rule, an interface rule).
//!
//! The names are those of the TOML configuration (serde, kebab-case) and of the command
//! line; the application turns [`Choice::NAMES`] into its argument parsers, so the stages
//! need no command-line crate.

/// A setting whose values are listed with their names.
pub trait Choice: Copy + PartialEq + Send + Sync + 'static {
    /// Every value with its name, in the order the help lists them.
    const NAMES: &'static [(Self, &'static str)];

    /// The name of this value (as in the TOML file and on the command line).
    fn choice_name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(v, _)| *v == self)
            .map(|(_, n)| *n)
            .unwrap_or("?")
    }

    /// The value called `name`, if any.
    fn from_choice_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(v, _)| *v)
    }
}
