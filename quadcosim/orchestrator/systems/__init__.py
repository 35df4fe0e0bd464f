"""Systems: FMU instances, connections and start values, from TOML and SSP, checked, and bound to live
instances."""
