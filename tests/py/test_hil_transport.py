"""Tier 2 (seconds): the transport scenario, thesis Sim II on the testbed."""


def test_transport_tracks_within_0_2_mm_and_keeps_the_squeeze(hil):
    r = hil("transport")
    assert r.rc == 0, r.out
    f = r.figures
    assert r.report["missed_cycles"] == 0
    assert not r.report["payload_dropped"]
    assert f["max_tracking_error_m"] <= 0.2e-3
    assert f["internal_force_max_dev_n"] <= 0.10 * 8.0
    # rest to rest: the payload ends 0.1 m from where it was grasped
    assert abs(f["final_position_m"] - 0.1) < 0.2e-3
