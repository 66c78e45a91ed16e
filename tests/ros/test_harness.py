"""The harness itself: domain leases are exclusive and stay in ROS's safe range."""

from __future__ import annotations

from ros_harness import DOMAIN_MAX, DomainLease


def test_leases_are_exclusive_and_in_range(monkeypatch) -> None:
    monkeypatch.setenv("FTC_TEST_DOMAIN_BASE", str(DOMAIN_MAX - 2))
    leases = [DomainLease() for _ in range(3)]
    try:
        domains = sorted(lease.domain for lease in leases)
        assert domains == [DOMAIN_MAX - 2, DOMAIN_MAX - 1, DOMAIN_MAX]
        try:
            DomainLease()
        except RuntimeError as e:
            assert "in use" in str(e)
        else:
            raise AssertionError("a fourth lease in a range of three was granted")
    finally:
        for lease in leases:
            lease.release()
    again = DomainLease()
    again.release()
