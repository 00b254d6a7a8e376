"""Static checks of the deployment files, which cannot be run on the development machines
(no Docker engine there): docker/compose.yaml and the CI workflow .github/workflows/ci.yml.

* both against their JSON schemas, with check-jsonschema's vendored copies (offline);
* docker/compose.yaml with 'docker compose config' when the docker CLI has its compose
  plugin, else with Debian's docker-compose 1.29 (skipped without either);
* docker/compose.yaml by reading it: the three services master, stub and station, all from
  docker/Dockerfile, ROS_MASTER_URI at the master service, and commands that use only what
  this repository has (make targets, the package's CLI, its launch files and their args);
* the workflow by reading it: it builds docker/Dockerfile and runs 'make test' in that image,
  and runs nothing of the project on the runner itself.

Every check is shown to fail on a broken copy of the file.
"""

import contextlib
import copy
import importlib.util
import io
import os
import re
import shlex
import shutil
import subprocess
import xml.etree.ElementTree as ET
from urllib.parse import urlsplit

import pytest
import yaml

COMPOSE = os.path.join("docker", "compose.yaml")
WORKFLOW = os.path.join(".github", "workflows", "ci.yml")
DOCKERFILE = os.path.join("docker", "Dockerfile")
SERVICES = ("master", "stub", "station")


def _run(cmd, **kwargs):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, **kwargs)


def _load(path):
    with open(path) as f:
        return yaml.safe_load(f)


def _dump(data, path):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        yaml.safe_dump(data, f, sort_keys=False)
    return path


# --- check-jsonschema ------------------------------------------------------------------------

def _vendored_schema(name):
    """Path of check-jsonschema's vendored schema NAME; fails when check-jsonschema is absent,
    None when this release of it has no such schema."""
    spec = importlib.util.find_spec("check_jsonschema")
    if spec is None or spec.origin is None:
        pytest.fail("check-jsonschema is not installed: run 'make setup'")
    path = os.path.join(os.path.dirname(spec.origin), "builtin_schemas", "vendor", name + ".json")
    return path if os.path.exists(path) else None


def _check_jsonschema(name, path):
    if _vendored_schema(name) is None:
        from importlib.metadata import version
        pytest.skip("check-jsonschema {} has no vendored '{}' schema (the releases for Python 3.8 "
                    "predate it; the Python 3.11 pin has it)".format(version("check-jsonschema"),
                                                                    name))
    return _check_jsonschema_main(["--builtin-schema", "vendor." + name, path])


def _check_jsonschema_main(args):
    """``python -m check_jsonschema ARGS`` as _run gives it (stderr with stdout), through its
    click command in this process: the same report and exit status, without an interpreter
    and jsonschema's imports per file."""
    from check_jsonschema import main
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        try:
            main.main(args, prog_name="check-jsonschema")
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return subprocess.CompletedProcess(["check-jsonschema"] + args, code, out.getvalue())


#: (schema, file, a valid piece of it, a broken replacement the schema must refuse, and
#: what its report must name)
SCHEMA_CASES = [
    ("github-workflows", WORKFLOW, "runs-on:", "runs_on:", "runs-on"),
    ("compose-spec", COMPOSE, "condition: service_started", "condition: service_up",
     "service_up"),
]


@pytest.mark.parametrize("schema,name,good,broken,named", SCHEMA_CASES,
                         ids=[c[0] for c in SCHEMA_CASES])
def test_file_matches_its_schema_and_a_broken_copy_does_not(schema, name, good, broken, named,
                                                            root, tmp_path):
    path = os.path.join(root, name)
    proc = _check_jsonschema(schema, path)
    assert proc.returncode == 0, proc.stdout
    with open(path) as f:
        text = f.read()
    assert good in text
    bad = tmp_path / os.path.basename(name)
    bad.write_text(text.replace(good, broken))
    proc = _check_jsonschema(schema, str(bad))
    assert proc.returncode != 0 and named in proc.stdout, proc.stdout


# --- docker compose config -------------------------------------------------------------------

def _docker_compose():
    """'docker compose' (the plugin), else Debian's docker-compose 1.29; skips without either."""
    exe = shutil.which("docker")
    why = "no docker CLI on this machine"
    if exe is not None:
        proc = _run([exe, "compose", "version"])
        if proc.returncode == 0:
            return [exe, "compose"]
        why = "the docker CLI has no compose plugin ('docker compose version': {})".format(
            proc.stdout.strip().splitlines()[0] if proc.stdout.strip() else
            "exit {}".format(proc.returncode))
    v1 = shutil.which("docker-compose")
    if v1 is not None:
        return [v1]
    pytest.skip("{} and no docker-compose: 'docker compose config' not run".format(why))


def _compose_config(path):
    env = dict(os.environ)
    env.pop("SCENARIO", None)
    return _run(_docker_compose() + ["-f", path, "config", "-q"], env=env)


def test_docker_compose_config_accepts_the_file(root):
    proc = _compose_config(os.path.join(root, COMPOSE))
    assert proc.returncode == 0, proc.stdout


def test_docker_compose_config_rejects_a_broken_file(root, tmp_path):
    data = _load(os.path.join(root, COMPOSE))
    data["services"]["station"]["depends_on"]["stub"]["condition"] = "service_up"
    proc = _compose_config(_dump(data, str(tmp_path / "docker" / "compose.yaml")))
    assert proc.returncode != 0, proc.stdout


# --- reading the compose file ----------------------------------------------------------------

_VAR = re.compile(r"\$(?:\$|\{([A-Za-z_][A-Za-z0-9_]*)(?::?-([^}]*))?\}|([A-Za-z_][A-Za-z0-9_]*))")


def _interpolate(text, problems, where):
    """Compose's interpolation with an empty environment: ${VAR:-default} gives the default;
    a variable without a default is a problem (it depends on the caller's environment)."""
    def sub(m):
        if m.group(0) == "$$":
            return "$"
        if m.group(2) is None:
            problems.append("{}: {} has no default".format(where, m.group(0)))
            return ""
        return m.group(2)
    return _VAR.sub(sub, text)


def _make_targets(root):
    with open(os.path.join(root, "Makefile")) as f:
        return {m.group(1) for m in re.finditer(r"^([A-Za-z0-9_-]+)\s*:(?!=)", f.read(), re.M)}


def _launch_args(root, name):
    """{arg: default} of launch/NAME, or None when there is no such launch file."""
    path = os.path.join(root, "launch", name)
    if not os.path.isfile(path):
        return None
    return {a.get("name"): a.get("default") for a in ET.parse(path).getroot().findall("arg")}


def _simple_commands(words):
    """Split shell words (from shlex with punctuation_chars) into simple commands."""
    out, cur = [], []
    for w in words:
        if w in ("&&", "||", ";", "|", "&", "\n"):
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(w)
    if cur:
        out.append(cur)
    return out


def _shell_split(script):
    lexer = shlex.shlex(script.replace("\\\n", " ").replace("\n", " ; "), posix=True,
                        punctuation_chars=True)
    lexer.whitespace_split = True
    return _simple_commands(list(lexer))


def _service_commands(command):
    """The simple commands a service runs: its command, or the script of 'bash -c SCRIPT'."""
    words = shlex.split(command) if isinstance(command, str) else [str(w) for w in command]
    if len(words) >= 3 and words[0] in ("bash", "sh", "/bin/bash", "/bin/sh") and words[1] == "-c":
        return _shell_split(words[2])
    return [words]


PYTHONS_IN_VENV = (".venv/bin/python", ".venv/bin/python3")
ROSLAUNCH_FLAGS = ("--wait", "--screen", "-v")


def _analyse_service(name, svc, root, problems):
    """Check one service's command; return what it runs: {'roscore': port} or
    {'cli': (raw words, argparse namespace)} or {'launch': (file, {arg: (raw, value)})}."""
    from airground_formation.cli import build_parser
    where = "services.{}.command".format(name)
    command = svc.get("command")
    if not command:
        problems.append("{}: missing (the image's default would run the test suite)".format(where))
        return {}
    found, sourced = {}, False
    targets = _make_targets(root)
    for raw_words in _service_commands(command):
        words = [_interpolate(w, problems, where) for w in raw_words]
        if words[0] == "exec":
            raw_words, words = raw_words[1:], words[1:]
        prog, args = words[0], words[1:]
        if prog in ("source", "."):
            if len(args) != 1 or not os.path.isfile(os.path.join(root, args[0])):
                problems.append("{}: sources {}, not a file of this repository".format(where, args))
            sourced = sourced or args == ["scripts/env.sh"]
        elif prog == "make":
            missing = [t for t in args if not t.startswith("-") and t not in targets]
            if missing or not args:
                problems.append("{}: make {}: not a target of the Makefile {}".format(
                    where, " ".join(args), sorted(targets)))
        elif prog == "roscore":
            port = 11311
            if args[:1] == ["-p"] and len(args) == 2 and args[1].isdigit():
                port = int(args[1])
            elif args:
                problems.append("{}: roscore {}: unexpected options".format(where, args))
            found["roscore"] = port
        elif prog in PYTHONS_IN_VENV or (prog in ("python", "python3") and sourced):
            if args[:2] != ["-m", "airground_formation"]:
                problems.append("{}: {} {}: not the package's CLI".format(where, prog, args))
                continue
            try:
                ns = build_parser().parse_args(args[2:])
            except SystemExit:
                problems.append("{}: python -m airground_formation {}: the CLI rejects these "
                                "arguments".format(where, " ".join(args[2:])))
                continue
            found["cli"] = (raw_words[3:], ns)
        elif prog == "roslaunch":
            if not sourced:
                problems.append("{}: roslaunch before 'source scripts/env.sh' (the image's "
                                "entrypoint sets up /opt/ros only, not the package)".format(where))
            flags = [a for a in args if a.startswith("-")]
            rest = [a for a in args if not a.startswith("-")]
            bad = [f for f in flags if f not in ROSLAUNCH_FLAGS]
            if bad:
                problems.append("{}: roslaunch options {} not allowed".format(where, bad))
            if len(rest) < 2 or rest[0] != "airground_formation":
                problems.append("{}: roslaunch {}: expected 'airground_formation FILE.launch "
                                "arg:=value ...'".format(where, rest))
                continue
            declared = _launch_args(root, rest[1])
            if declared is None:
                problems.append("{}: launch/{} does not exist".format(where, rest[1]))
                continue
            given = {}
            raw_rest = [a for a in raw_words[1:] if not a.startswith("-")]
            for raw, arg in zip(raw_rest[2:], rest[2:]):
                key, sep, value = arg.partition(":=")
                if not sep:
                    problems.append("{}: {}: not an arg:=value".format(where, arg))
                elif key not in declared:
                    problems.append("{}: {} is not an arg of launch/{} {}".format(
                        where, key, rest[1], sorted(declared)))
                else:
                    given[key] = (raw.partition(":=")[2], value)
            missing = [k for k, d in declared.items() if d is None and k not in given]
            if missing:
                problems.append("{}: launch/{} needs {}".format(where, rest[1], missing))
            found["launch"] = (rest[1], given, declared)
        else:
            problems.append("{}: '{}' is not a make target, the package's CLI, a launch file of "
                            "launch/ or roscore".format(where, " ".join(raw_words)))
    return found


def _environment(svc):
    env = svc.get("environment") or {}
    if isinstance(env, list):
        env = dict(e.partition("=")[::2] for e in env)
    return {str(k): str(v) for k, v in env.items()}


def _builds_dockerfile(svc, root):
    build = svc.get("build")
    if build is None:
        return False
    if isinstance(build, str):
        build = {"context": build}
    context = os.path.normpath(os.path.join(root, "docker", build.get("context", ".")))
    dockerfile = os.path.normpath(os.path.join(context, build.get("dockerfile", "Dockerfile")))
    return context == os.path.normpath(root) and dockerfile == os.path.join(root, DOCKERFILE)


def _compose_problems(data, root):
    """What is wrong with a parsed docker/compose.yaml (as if it lay in ROOT/docker/)."""
    problems = []
    services = (data or {}).get("services") or {}
    if sorted(services) != sorted(SERVICES):
        return ["services: expected exactly {}, got {}".format(list(SERVICES), sorted(services))]
    # The same image for all: built from docker/Dockerfile with the repository as context.
    built = {s.get("image") for s in services.values() if _builds_dockerfile(s, root)}
    for name, svc in services.items():
        if not _builds_dockerfile(svc, root) and not (svc.get("image") and
                                                       svc.get("image") in built):
            problems.append("services.{}: neither builds {} (context: the repository) nor uses "
                            "the image built from it".format(name, DOCKERFILE))
    if not os.path.isfile(os.path.join(root, DOCKERFILE)):
        problems.append("{} does not exist".format(DOCKERFILE))
    runs = {name: _analyse_service(name, svc, root, problems) for name, svc in services.items()}
    # ROS networking: every service at the master service, each under its own name.
    port = runs["master"].get("roscore")
    if port is None:
        problems.append("services.master: does not run roscore")
    for name, svc in services.items():
        env = _environment(svc)
        uri = urlsplit(env.get("ROS_MASTER_URI", ""))
        if (uri.scheme, uri.hostname, uri.port) != ("http", "master", port or 11311):
            problems.append("services.{}: ROS_MASTER_URI {!r} is not http://master:{}".format(
                name, env.get("ROS_MASTER_URI"), port or 11311))
        if env.get("ROS_HOSTNAME") not in (name, svc.get("hostname")):
            problems.append("services.{}: ROS_HOSTNAME {!r} is not the service's name".format(
                name, env.get("ROS_HOSTNAME")))
    # The stub: reachable from the station, mocap to the station.
    cli = runs["stub"].get("cli")
    if cli is None or cli[1].command != "stub":
        problems.append("services.stub: does not run 'python -m airground_formation stub'")
        return problems
    raw_stub, stub = cli
    if stub.host != "0.0.0.0":
        problems.append("services.stub: --host {} is not reachable from the station (0.0.0.0)"
                        .format(stub.host))
    if stub.mocap_host != "station":
        problems.append("services.stub: --mocap-host {} is not the station service".format(
            stub.mocap_host))
    # The station: lab.launch, its links at the stub, its relay on 0.0.0.0 at the stub's port.
    launch = runs["station"].get("launch")
    if launch is None or launch[0] != "lab.launch":
        problems.append("services.station: does not roslaunch airground_formation lab.launch")
        return problems
    _, given, declared = launch

    def arg(key):
        return given[key][1] if key in given else declared.get(key)

    for body in ("drone", "g1", "g2"):
        want = "stub:{}".format(stub.command_port)
        if arg(body + "_peer") != want:
            problems.append("services.station: {}_peer:={} is not the stub service ({})".format(
                body, arg(body + "_peer"), want))
    if arg("relay") not in (None, "true"):
        problems.append("services.station: relay:={}: the stub's mocap needs the relay".format(
            arg("relay")))
    if arg("mocap_bind") != "0.0.0.0":
        problems.append("services.station: mocap_bind:={} does not take the stub's datagrams "
                        "(0.0.0.0)".format(arg("mocap_bind")))
    if str(arg("mocap_port")) != str(stub.mocap_port):
        problems.append("services.station: mocap_port {} is not the stub's --mocap-port {}"
                        .format(arg("mocap_port"), stub.mocap_port))
    # The relay asks the stub's NatNet server for its models and takes the frames it unicasts
    # (compose.held.yaml once replaced the station's command without these two, and its
    # station waited with no pose)
    if arg("natnet_server") != "stub":
        problems.append("services.station: natnet_server:={} is not the stub service".format(
            arg("natnet_server")))
    if arg("multicast_group") not in ("unicast", "none"):
        problems.append("services.station: multicast_group:={}: the stub streams NatNet "
                        "unicast".format(arg("multicast_group")))
    # One scenario for both, written the same way (the same variable), and shipped.
    raw_scenario = raw_stub[raw_stub.index("--scenario") + 1] if "--scenario" in raw_stub else None
    if given.get("scenario", (None,))[0] != raw_scenario:
        problems.append("services: the stub's --scenario {!r} and the station's scenario:= {!r} "
                        "differ".format(raw_scenario, given.get("scenario", (None,))[0]))
    if not (os.path.isfile(os.path.join(root, "config", "scenarios", stub.scenario + ".yaml"))
            or os.path.isfile(os.path.join(root, stub.scenario))):
        problems.append("services.stub: scenario {} is not shipped".format(stub.scenario))
    # The station's bridge resolves 'stub' when it starts: the stub must be up first.
    depends = services["station"].get("depends_on") or {}
    for needed in ("master", "stub"):
        if needed not in depends:
            problems.append("services.station: depends_on lacks {}".format(needed))
    return problems


def test_compose_runs_master_stub_and_station_from_this_repository(root):
    data = _load(os.path.join(root, COMPOSE))
    assert _compose_problems(data, root) == []
    services = data["services"]
    assert set(services) == set(SERVICES)
    for svc in services.values():
        assert _environment(svc)["ROS_MASTER_URI"] == "http://master:11311"


def _set_station_script(data, old, new):
    svc = data["services"]["station"]
    script = svc["command"][2]
    assert old in script, script
    svc["command"][2] = script.replace(old, new)


def _set_stub_arg(data, flag, value):
    cmd = data["services"]["stub"]["command"]
    cmd[cmd.index(flag) + 1] = value


BROKEN_COMPOSE = {
    "two_services_merged": (lambda d: d["services"].pop("stub"), "expected exactly"),
    "another_dockerfile": (lambda d: [s["build"].update(dockerfile="docker/Dockerfile.dev")
                                      for s in d["services"].values()], "neither builds"),
    "other_image_unbuilt": (lambda d: (d["services"]["stub"].pop("build"),
                                       d["services"]["stub"].update(image="ros:noetic")),
                            "services.stub: neither builds"),
    "master_uri_localhost": (lambda d: d["services"]["station"]["environment"].update(
        ROS_MASTER_URI="http://localhost:11311"), "services.station: ROS_MASTER_URI"),
    "master_uri_no_port": (lambda d: d["services"]["stub"]["environment"].update(
        ROS_MASTER_URI="http://master"), "services.stub: ROS_MASTER_URI"),
    "hostname_of_another_service": (lambda d: d["services"]["station"]["environment"].update(
        ROS_HOSTNAME="master"), "services.station: ROS_HOSTNAME"),
    "no_roscore": (lambda d: d["services"]["master"].update(command=["rosmaster"]),
                   "'rosmaster' is not a make target"),
    "no_command": (lambda d: d["services"]["master"].pop("command"), "services.master.command"),
    "unknown_make_target": (lambda d: d["services"]["master"].update(command="make deploy"),
                            "make deploy: not a target"),
    "missing_launch_file": (lambda d: _set_station_script(d, "lab.launch", "field.launch"),
                            "launch/field.launch does not exist"),
    "undeclared_launch_arg": (lambda d: _set_station_script(d, "mocap_bind:=", "relay_bind:="),
                              "relay_bind is not an arg of launch/lab.launch"),
    "roslaunch_unsourced": (lambda d: _set_station_script(d, "source scripts/env.sh &&", ""),
                            "roslaunch before 'source scripts/env.sh'"),
    "other_program": (lambda d: _set_station_script(d, "exec roslaunch", "sleep 5 && exec "
                                                    "roslaunch"), "'sleep 5' is not"),
    "env_var_without_default": (lambda d: _set_stub_arg(d, "--scenario", "${SCENARIO}"),
                                "${SCENARIO} has no default"),
    "bad_stub_flag": (lambda d: d["services"]["stub"]["command"].__setitem__(
        d["services"]["stub"]["command"].index("--mocap-host"), "--mocap-hostname"),
                      "the CLI rejects"),
    "stub_on_loopback": (lambda d: _set_stub_arg(d, "--host", "127.0.0.1"), "--host 127.0.0.1"),
    "mocap_to_loopback": (lambda d: _set_stub_arg(d, "--mocap-host", "127.0.0.1"),
                          "--mocap-host 127.0.0.1"),
    "mocap_port_mismatch": (lambda d: _set_stub_arg(d, "--mocap-port", "7412"),
                            "mocap_port 7411 is not the stub's --mocap-port 7412"),
    "peer_on_loopback": (lambda d: _set_station_script(d, "g1_peer:=stub:7410",
                                                       "g1_peer:=127.0.0.1:7410"), "g1_peer"),
    "relay_on_loopback": (lambda d: _set_station_script(d, "mocap_bind:=0.0.0.0", ""),
                          "mocap_bind:=127.0.0.1"),
    "scenario_mismatch": (lambda d: _set_stub_arg(d, "--scenario", "${SCENARIO:-exp_line_segment}"),
                          "differ"),
    "scenario_not_shipped": (lambda d: (_set_stub_arg(d, "--scenario", "${SCENARIO:-nowhere}"),
                                        _set_station_script(d, "${SCENARIO:-exp_triangle_top}",
                                                            "${SCENARIO:-nowhere}")),
                             "scenario nowhere is not shipped"),
    "station_before_stub": (lambda d: d["services"]["station"]["depends_on"].pop("stub"),
                            "depends_on lacks stub"),
}


# --- reading the workflow --------------------------------------------------------------------

DOCKER_OPTIONS_WITH_VALUE = {"-e", "--env", "-v", "--volume", "-w", "--workdir", "-u", "--user",
                             "--name", "--network", "--entrypoint", "--env-file", "--platform",
                             "-p", "--publish", "--shm-size", "--ulimit", "--build-arg",
                             "--target", "--cache-from", "--label", "--progress"}


def _docker_args(args):
    """(options {flag: [values]}, positionals) of a docker subcommand; positionals stop at the
    first one for 'docker run' (the image), whose remaining words are the command."""
    opts, pos, i = {}, [], 0
    while i < len(args):
        a = args[i]
        if a.startswith("-") and not pos:
            flag, eq, value = a.partition("=")
            if not eq and (flag in DOCKER_OPTIONS_WITH_VALUE or flag in ("-f", "--file", "-t",
                                                                          "--tag")):
                i += 1
                value = args[i] if i < len(args) else ""
            opts.setdefault(flag, []).append(value if (eq or value) else True)
        else:
            pos.append(a)
        i += 1
    return opts, pos


def _workflow_problems(data, root):
    """What is wrong with a parsed CI workflow: it must build docker/Dockerfile with the
    repository as context, then run 'make test' in that image, and run make nowhere else."""
    problems = []
    data = data or {}
    if not (data.get("on") or data.get(True)):  # YAML 1.1 reads the key 'on' as true
        problems.append("on: no trigger")
    jobs = data.get("jobs") or {}
    if not jobs:
        return problems + ["jobs: none"]
    tested = False
    for job_name, job in jobs.items():
        built = set()
        for i, step in enumerate(job.get("steps") or []):
            where = "jobs.{}.steps[{}]".format(job_name, i)
            for cmd in _shell_split(str(step.get("run", ""))):
                if cmd[0] == "make":
                    problems.append("{}: runs '{}' on the runner, not in the image".format(
                        where, " ".join(cmd)))
                if cmd[0] != "docker" or len(cmd) < 2:
                    continue
                opts, pos = _docker_args(cmd[2:])
                if cmd[1] == "build":
                    files = opts.get("-f", []) + opts.get("--file", [])
                    dockerfile = files[-1] if files else "Dockerfile"
                    if not os.path.isfile(os.path.join(root, str(dockerfile))):
                        problems.append("{}: docker build -f {}: no such file".format(
                            where, dockerfile))
                    elif os.path.normpath(str(dockerfile)) != DOCKERFILE:
                        problems.append("{}: builds {}, not {}".format(where, dockerfile,
                                                                       DOCKERFILE))
                    elif pos != ["."]:
                        problems.append("{}: docker build context {} is not the repository "
                                        "(.)".format(where, pos))
                    else:
                        built.update(str(t) for t in opts.get("-t", []) + opts.get("--tag", []))
                elif cmd[1] == "run":
                    if not pos:
                        problems.append("{}: docker run without an image".format(where))
                    elif pos[0] not in built:
                        problems.append("{}: docker run {}: not the image built from {} in an "
                                        "earlier step of this job".format(where, pos[0],
                                                                          DOCKERFILE))
                    elif pos[1:] != ["make", "test"]:
                        problems.append("{}: docker run {} {}: not 'make test'".format(
                            where, pos[0], " ".join(pos[1:])))
                    else:
                        tested = True
    if not tested:
        problems.append("no step runs 'make test' in the image built from {}".format(DOCKERFILE))
    return problems


def test_workflow_builds_the_dockerfile_and_runs_make_test_in_it(root):
    data = _load(os.path.join(root, WORKFLOW))
    assert _workflow_problems(data, root) == []
    runs = [s.get("run", "") for job in data["jobs"].values() for s in job["steps"]]
    assert any("docker build -f docker/Dockerfile" in r for r in runs)
    assert any(r.rstrip().endswith("make test") and r.startswith("docker run") for r in runs)


def _job(data):
    return next(iter(data["jobs"].values()))


def _replace_run(data, old, new):
    for step in _job(data)["steps"]:
        if old in step.get("run", ""):
            step["run"] = step["run"].replace(old, new)
            return
    raise AssertionError("no step runs {!r}".format(old))


BROKEN_WORKFLOW = {
    "missing_dockerfile": (lambda d: _replace_run(d, "docker/Dockerfile", "docker/Dockerfile.ci"),
                           "docker/Dockerfile.ci: no such file"),
    "root_dockerfile": (lambda d: _replace_run(d, "-f docker/Dockerfile ", ""),
                        "docker build -f Dockerfile: no such file"),
    "wrong_context": (lambda d: _replace_run(d, "airground_formation:ci .",
                                             "airground_formation:ci docker"),
                      "context ['docker']"),
    "no_build": (lambda d: _job(d)["steps"].pop(1), "not the image built"),
    "run_before_build": (lambda d: _job(d)["steps"].reverse(), "not the image built"),
    "other_image": (lambda d: _replace_run(d, "--rm airground_formation:ci",
                                           "--rm ros:noetic-ros-base-focal"),
                    "docker run ros:noetic-ros-base-focal"),
    "make_run_not_test": (lambda d: _replace_run(d, "ci make test", "ci make run"),
                          "not 'make test'"),
    "default_command_only": (lambda d: _replace_run(d, "ci make test", "ci"), "not 'make test'"),
    "make_test_on_the_runner": (lambda d: _job(d)["steps"].append(
        {"name": "on the runner", "run": "sudo true\nmake test"}), "runs 'make test' on the runner"),
    "no_trigger": (lambda d: (d.pop("on", None), d.pop(True, None)), "on: no trigger"),
}


#: what each checker reads: (file, its broken copies, the checker)
CHECKERS = {"compose": (COMPOSE, BROKEN_COMPOSE, _compose_problems),
            "workflow": (WORKFLOW, BROKEN_WORKFLOW, _workflow_problems)}


@pytest.mark.parametrize("kind,case", [(k, c) for k in sorted(CHECKERS)
                                       for c in sorted(CHECKERS[k][1])])
def test_check_catches(root, tmp_path, kind, case):
    """Each broken copy of docker/compose.yaml or the workflow is reported, with the
    right reason."""
    name, broken, problems_of = CHECKERS[kind]
    data = copy.deepcopy(_load(os.path.join(root, name)))
    mutate, expected = broken[case]
    mutate(data)
    problems = problems_of(_load(_dump(data, str(tmp_path / os.path.basename(name)))), root)
    assert any(expected in p for p in problems), problems


# --- the compose overrides -------------------------------------------------------------------
# docker/compose.held.yaml (the formation starts by itself and the launch ends once it has
# held) and docker/compose.host.yaml (the host's network, for an engine without user-defined
# networks), both used by scripts/docker-compose-check.sh on top of docker/compose.yaml.

HELD = os.path.join("docker", "compose.held.yaml")
HOST = os.path.join("docker", "compose.host.yaml")


def _merge(base, override):
    """Compose's merge of an override file, as far as these files need it: mappings merged
    key by key, sequences (a service's command) replaced, extra_hosts and expose joined."""
    if not (isinstance(base, dict) and isinstance(override, dict)):
        return copy.deepcopy(override)
    out = copy.deepcopy(base)
    for key, value in override.items():
        if key in ("extra_hosts", "expose") and isinstance(out.get(key), list):
            out[key] = out[key] + [v for v in value if v not in out[key]]
        elif key in out:
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _held_problems(data, root):
    """compose.yaml merged with compose.held.yaml: still a sound testbed, whose station starts
    the formation itself and ends once it has held."""
    problems = _compose_problems(data, root)
    found = _analyse_service("station", data["services"]["station"], root, [])
    if "launch" not in found:
        return problems + ["services.station: no roslaunch"]
    _, given, declared = found["launch"]
    value = {k: (given[k][1] if k in given else declared.get(k)) for k in declared}
    if value.get("auto_start") != "true":
        problems.append("services.station: auto_start:={}: the formation would wait for "
                        "/formation/start".format(value.get("auto_start")))
    try:
        hold = float(value.get("hold_time") or 0)
    except ValueError:
        hold = 0.0
    if hold <= 0:
        problems.append("services.station: hold_time:={}: the launch would never end".format(
            value.get("hold_time")))
    return problems


def _host_problems(data):
    """compose.yaml merged with compose.host.yaml: every service on the host's network, with
    the three service names resolving to the host's loopback."""
    problems = []
    for name, svc in ((data or {}).get("services") or {}).items():
        if svc.get("network_mode") != "host":
            problems.append("services.{}: network_mode {!r} is not host".format(
                name, svc.get("network_mode")))
        if svc.get("networks"):
            problems.append("services.{}: networks with network_mode host".format(name))
        hosts = svc.get("extra_hosts") or []
        if isinstance(hosts, list):   # "name:ip" (or "name=ip", as newer 'compose config' writes)
            hosts = dict(re.split(r"[:=]", h, maxsplit=1) for h in hosts)
        for other in SERVICES:
            if hosts.get(other) != "127.0.0.1":
                problems.append("services.{}: extra_hosts does not map {} to 127.0.0.1".format(
                    name, other))
    return problems


def _merged(root, *overrides):
    data = _load(os.path.join(root, COMPOSE))
    for name in overrides:
        data = _merge(data, _load(os.path.join(root, name)))
    return data


def test_docker_compose_config_accepts_the_overrides(root):
    env = dict(os.environ)
    env.pop("SCENARIO", None)
    proc = _run(_docker_compose() + ["-f", os.path.join(root, COMPOSE), "-f",
                                     os.path.join(root, HELD), "-f", os.path.join(root, HOST),
                                     "config"], env=env)
    assert proc.returncode == 0, proc.stdout
    merged = yaml.safe_load(proc.stdout)
    assert _host_problems(merged) == []
    assert "hold_time:=5" in merged["services"]["station"]["command"][2]


@pytest.mark.parametrize("name", [HELD, HOST])
def test_override_matches_the_compose_schema(root, name):
    proc = _check_jsonschema("compose-spec", os.path.join(root, name))
    assert proc.returncode == 0, proc.stdout


def test_held_override_starts_the_formation_and_ends_once_held(root):
    assert _held_problems(_merged(root, HELD), root) == []
    assert _held_problems(_merged(root, HELD, HOST), root) == []


def test_host_override_puts_all_three_on_the_host_network(root):
    assert _host_problems(_merged(root, HOST)) == []
    assert _host_problems(_merged(root, HELD, HOST)) == []
    # without the override, none is on the host's network
    assert len(_host_problems(_merged(root))) >= len(SERVICES)


def _held_script(data, old, new):
    svc = data["services"]["station"]
    assert old in svc["command"][2], svc["command"][2]
    svc["command"][2] = svc["command"][2].replace(old, new)


BROKEN_OVERRIDES = {
    "no_auto_start": (HELD, lambda d: _held_script(d, "auto_start:=true", ""), "auto_start"),
    "no_hold_time": (HELD, lambda d: _held_script(d, " hold_time:=${HOLD_TIME:-5}", ""),
                     "hold_time"),
    "zero_hold_time": (HELD, lambda d: _held_script(d, "${HOLD_TIME:-5}", "${HOLD_TIME:-0}"),
                       "hold_time:=0"),
    "held_breaks_the_testbed": (HELD, lambda d: _held_script(d, "g2_peer:=stub:7410",
                                                             "g2_peer:=127.0.0.1:7410"),
                                "g2_peer"),
    "one_left_on_its_network": (HOST, lambda d: d["services"]["stub"].pop("network_mode"),
                                "services.stub: network_mode"),
    "name_unresolved": (HOST, lambda d: d["services"]["master"]["extra_hosts"].remove(
        "station:127.0.0.1"), "does not map station"),
}


@pytest.mark.parametrize("case", sorted(BROKEN_OVERRIDES))
def test_override_check_catches(root, tmp_path, case):
    name, mutate, expected = BROKEN_OVERRIDES[case]
    broken = _load(os.path.join(root, name))
    mutate(broken)
    broken = _load(_dump(broken, str(tmp_path / os.path.basename(name))))
    others = [o for o in (HELD, HOST) if o != name]
    data = _merge(_merged(root, *others), broken) if name == HOST else \
        _merge(_merged(root), broken)
    problems = _held_problems(data, root) if name == HELD else _host_problems(data)
    assert any(expected in p for p in problems), problems
