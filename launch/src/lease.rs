//! The DDS domain a launch runs on, held (and locked) while it runs.

use std::{
    fs::File,
    net::UdpSocket,
    path::{Path, PathBuf},
};

use ftc_ros::env;

use crate::{sys, DomainChoice, LaunchError};

/// Domains probed when none is given (the test harness uses 10 and up; the
/// launcher starts higher to keep out of its way).
const AUTO_DOMAINS: std::ops::RangeInclusive<u16> = 40..=env::DOMAIN_ID_MAX;

/// A DDS domain held for the launch. An automatically chosen one is also
/// locked with the test harness's lock files, so concurrent launches and
/// tests keep to their own domains.
#[derive(Debug)]
pub struct DomainLease {
    /// The domain.
    pub domain_id: u16,
    _lock: Option<File>,
}

/// The domain to run on. A free one is the first of 40..=101 (from the
/// given start) that no launch or test has locked and on which no DDS
/// participant of this host holds the first participant port.
/// Lock files live in `FTC_TEST_LOCK_DIR` (default: the temp dir), as the
/// test harness's do.
pub fn choose_domain(choice: DomainChoice) -> Result<DomainLease, LaunchError> {
    let lock_dir = std::env::var_os("FTC_TEST_LOCK_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    choose_domain_locked_in(choice, &lock_dir)
}

/// [`choose_domain`] with the lock files in `lock_dir`.
pub fn choose_domain_locked_in(
    choice: DomainChoice,
    lock_dir: &Path,
) -> Result<DomainLease, LaunchError> {
    let (fixed, start) = match choice {
        DomainChoice::Fixed(d) => (Some(d), *AUTO_DOMAINS.start()),
        DomainChoice::FromEnv => match std::env::var(env::DOMAIN_ID_VAR) {
            Ok(v) if !v.trim().is_empty() => {
                (Some(env::parse_domain_id(Some(&v))?), *AUTO_DOMAINS.start())
            }
            _ => (None, *AUTO_DOMAINS.start()),
        },
        DomainChoice::FreeFrom(d) => (None, d),
    };
    if let Some(domain_id) = fixed {
        if domain_id > env::DOMAIN_ID_MAX {
            return Err(LaunchError::BadOption {
                option: "--domain-id",
                value: domain_id.to_string(),
                reason: format!("out of range; use 0..={}", env::DOMAIN_ID_MAX),
            });
        }
        return Ok(DomainLease {
            domain_id,
            _lock: None,
        });
    }
    let (lo, hi) = (*AUTO_DOMAINS.start(), *AUTO_DOMAINS.end());
    let start = start.clamp(lo, hi);
    for domain_id in (start..=hi).chain(lo..start) {
        let Some(lock) = sys::try_lock(&lock_dir.join(format!("ftc-ros-domain-{domain_id}.lock")))
        else {
            continue;
        };
        if domain_looks_free(domain_id) {
            return Ok(DomainLease {
                domain_id,
                _lock: Some(lock),
            });
        }
    }
    Err(LaunchError::Domain {
        reason: format!(
            "every domain in {}..={} is locked or in use; give one with --domain-id",
            AUTO_DOMAINS.start(),
            AUTO_DOMAINS.end()
        ),
    })
}

/// Whether no DDS participant on this host uses `domain_id`: the first
/// participant's unicast discovery port (RTPS: 7400 + 250·d + 10) is free.
fn domain_looks_free(domain_id: u16) -> bool {
    let port = 7400 + 250 * domain_id + 10;
    UdpSocket::bind(("0.0.0.0", port)).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_explicit_domain_is_taken_and_checked() {
        assert_eq!(
            choose_domain(DomainChoice::Fixed(42)).unwrap().domain_id,
            42
        );
        assert!(choose_domain(DomainChoice::Fixed(150)).is_err());
    }

    #[test]
    fn free_domains_are_distinct_while_held() {
        let dir = std::env::temp_dir().join(format!("ftc-launch-domains-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = choose_domain_locked_in(DomainChoice::FreeFrom(90), &dir).unwrap();
        let b = choose_domain_locked_in(DomainChoice::FreeFrom(90), &dir).unwrap();
        assert!(a.domain_id >= 90 && b.domain_id != a.domain_id);
        let c = choose_domain_locked_in(DomainChoice::FreeFrom(200), &dir).unwrap();
        assert!(AUTO_DOMAINS.contains(&c.domain_id));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_automatic_domain_is_locked_while_held() {
        let dir = std::env::temp_dir().join(format!("ftc-launch-locks-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.lock");
        let held = sys::try_lock(&path).expect("first lock");
        assert!(sys::try_lock(&path).is_none(), "a second lock must fail");
        drop(held);
        assert!(sys::try_lock(&path).is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
