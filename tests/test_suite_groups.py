"""The suite's pytest-xdist setup (tests/conftest.py, harness.py): every collected module that uses one of the
shared session fixtures is listed with it, so under scripts/test's two workers the fixture is computed once;
and each worker of one run has a ROS domain of its own."""

from harness import SHARED_SESSION_FIXTURES, ros_domain_id


def test_every_module_using_a_shared_session_fixture_is_grouped_with_it(request):
    missing = set()
    for item in request.session.items:
        module, info = item.nodeid.split("::")[0], getattr(item, "_fixtureinfo", None)
        for name, modules in SHARED_SESSION_FIXTURES.items():
            definitions = info.name2fixturedefs.get(name, ()) if info is not None else ()
            if definitions and definitions[-1].scope == "session" and module not in modules:
                missing.add((name, module))
    assert not missing, f"add to harness.SHARED_SESSION_FIXTURES: {sorted(missing)}"


def test_the_workers_of_one_run_have_distinct_ros_domains(monkeypatch):
    for run in ("a-run-id", "another-run-id"):
        monkeypatch.setenv("PYTEST_XDIST_TESTRUNUID", run)
        domains = []
        for k in range(8):
            monkeypatch.setenv("PYTEST_XDIST_WORKER", f"gw{k}")
            domains.append(ros_domain_id())
        assert len(set(domains)) == 8 and all(1 <= d <= 100 for d in domains), domains
