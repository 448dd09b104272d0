//! A suite method's configuration: the run's `Config` with the suite's and the method's
//! TOML sections merged over it.

use crate::app::config::Config;
use crate::core::error::{Error, Result};

/// Merges `over` into `base`, table by table (a value of `over` replaces the one of
/// `base`; tables merge recursively).
pub(super) fn merge(base: &mut toml::Value, over: &toml::Table) {
    let toml::Value::Table(table) = base else {
        *base = toml::Value::Table(over.clone());
        return;
    };
    for (key, value) in over {
        match (table.get_mut(key), value) {
            (Some(existing @ toml::Value::Table(_)), toml::Value::Table(sub)) => {
                merge(existing, sub)
            }
            _ => {
                table.insert(key.clone(), value.clone());
            }
        }
    }
}

/// The configuration sections a built-in method's settings may set.
const METHOD_SECTIONS: [&str; 6] = [
    "packing",
    "dem_thermal",
    "dem_elastic",
    "fft",
    "fem",
    "homogeneous_test",
];

/// `base` with the tables `layers` merged in, in order, checked section by section.
pub(super) fn merged_config(base: &Config, layers: &[&toml::Table], what: &str) -> Result<Config> {
    let mut value = toml::Value::try_from(base).map_err(|e| {
        Error::invalid(format!("{what}: the configuration does not serialize: {e}"))
    })?;
    for layer in layers {
        for key in layer.keys() {
            if !METHOD_SECTIONS.contains(&key.as_str()) {
                return Err(Error::invalid(format!(
                    "{what}: settings key `{key}` is not a method's configuration section (one of {})",
                    METHOD_SECTIONS.join(", ")
                )));
            }
        }
        merge(&mut value, layer);
    }
    let config: Config = value.try_into().map_err(|e: toml::de::Error| {
        Error::invalid(format!("{what}: {}", e.message().replace('\n', " ")))
    })?;
    config.packing.validate()?;
    config.dem_thermal.validate()?;
    config.dem_elastic.validate()?;
    config.fft.validate()?;
    config.fem.validate()?;
    Ok(config)
}
