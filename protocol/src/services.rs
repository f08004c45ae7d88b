//! iceoryx2 service names. Every name lives under `chainsim/<run id>/`, so two runs on one
//! machine never see each other's services.

/// A run id is embedded in service names: keep it to characters every backend accepts.
pub fn validate_run_id(run: &str) -> Result<(), String> {
    if run.is_empty() || run.len() > 48 {
        return Err(format!("run id {run:?} must be 1 to 48 characters long"));
    }
    if !run
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(format!(
            "run id {run:?} may contain only ASCII letters, digits, '-' and '_'"
        ));
    }
    Ok(())
}

pub fn service_name(run: &str, leaf: &str) -> String {
    format!("chainsim/{run}/{leaf}")
}
