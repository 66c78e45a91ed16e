//! The simulator's services: `inject_fault`, `clear_faults`,
//! `load_scenario` and `reset_episode`, as [`PandaSim`] methods that take
//! the request and give the response (the node's endpoints send it).

use ftc_msgs::{
    ftc_interfaces::{
        InjectFaultRequest, InjectFaultResponse, LoadScenarioRequest, LoadScenarioResponse,
        ResetEpisodeRequest, ResetEpisodeResponse,
    },
    std_srvs::TriggerResponse,
};

use super::{diagnostics::unit, faults::Configured, PandaSim};
use crate::faults::parse_inject_fault;

impl PandaSim {
    /// `InjectFault`: a fault on one joint, now, for this episode (a reset
    /// applies the scenario's faults again).
    /// Long answers (a quoted bad value) are cut where they are sent
    /// ([`ftc_ros::serve_pending`]).
    pub fn inject_fault(&mut self, req: &InjectFaultRequest) -> InjectFaultResponse {
        let names = self.hardware().joint_names().each_ref().map(String::as_str);
        let cmd = match parse_inject_fault(req, &names) {
            Ok(cmd) => cmd,
            Err(e) => {
                return InjectFaultResponse {
                    success: false,
                    message: e.to_string(),
                }
            }
        };
        let fault = cmd.fault;
        let env = self.hardware_mut().env_mut();
        if let Err(e) = env.set_fault(cmd.joint_index, Some(fault)) {
            return InjectFaultResponse {
                success: false,
                message: e.to_string(),
            };
        }
        self.rebuild_fault_list();
        self.fill_state();
        InjectFaultResponse {
            success: true,
            message: format!(
                "{}: {} from step {} of episode {}, until the next reset",
                cmd.joint,
                Configured {
                    fault: &fault,
                    unit: unit(cmd.joint_index)
                },
                self.env().step_index(),
                self.episode()
            ),
        }
    }

    /// `ClearFaults` (`std_srvs/Trigger`): every joint healthy, now.
    pub fn clear_faults(&mut self) -> TriggerResponse {
        let had = self.fault_count();
        self.hardware_mut().env_mut().clear_faults();
        self.rebuild_fault_list();
        self.fill_state();
        TriggerResponse {
            success: true,
            message: format!(
                "cleared {had} fault(s) for this episode; scenario '{}' applies its faults again at the next reset",
                self.hardware().next_scenario()
            ),
        }
    }

    /// `LoadScenario`: the scenario of the following episodes (from the next
    /// reset).
    pub fn load_scenario(&mut self, req: &LoadScenarioRequest) -> LoadScenarioResponse {
        match self.set_next_scenario(&req.scenario) {
            Ok(n) => LoadScenarioResponse {
                success: true,
                message: format!(
                    "loaded scenario '{}' ({n} fault(s)); it applies from the next reset",
                    self.hardware().next_scenario()
                ),
            },
            Err(e) => LoadScenarioResponse {
                success: false,
                message: e,
            },
        }
    }

    /// `ResetEpisode`: optionally switch scenario, then reset with the seed.
    pub fn reset_episode(&mut self, req: &ResetEpisodeRequest) -> ResetEpisodeResponse {
        if !req.scenario.trim().is_empty() {
            if let Err(e) = self.set_next_scenario(&req.scenario) {
                return ResetEpisodeResponse {
                    success: false,
                    message: format!("not reset: {e}"),
                };
            }
        }
        self.reset(req.seed);
        ResetEpisodeResponse {
            success: true,
            message: format!(
                "episode {} started: seed {}, scenario '{}'",
                self.episode(),
                req.seed,
                self.hardware().scenario()
            ),
        }
    }

    /// Loads `spec` as the scenario of the next reset; returns its number of
    /// faults, or the reason (with file and line) it did not load.
    pub fn set_next_scenario(&mut self, spec: &str) -> Result<usize, String> {
        self.hardware_mut().set_next_scenario(spec)
    }
}
