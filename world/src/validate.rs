//! Scenario checks that types cannot express.
//!
//! OWNER: world-sim helper.

use crate::scenario::Scenario;

pub fn validate(s: &Scenario) -> Result<(), (String, String)> {
    if s.controller.d_chain >= s.rab.range * 100.0 {
        return Err((
            "controller.d_chain".into(),
            format!(
                "{} cm must be below the RAB range ({} cm)",
                s.controller.d_chain,
                s.rab.range * 100.0
            ),
        ));
    }
    Ok(())
}
