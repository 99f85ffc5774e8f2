#!/usr/bin/env python3
"""Static checks of deploy/ (Dockerfile, compose.yaml, k8s kustomize) against the services' configs.

No Docker engine is needed. Usage:
    check_deploy.py --root REPO {compose,kustomize,apt,consistency,runtime-libs,selftest} [--bin-dir DIR]
Exit codes: 0 pass, 1 a check failed (each failure is printed as "FAIL: ..."), 77 skipped because a tool
(python3-yaml, kubectl, apt-cache, readelf/dpkg) or its input is missing here.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

SKIP = 77

# key = compose service / k8s name / Dockerfile target; binary = "rackscan-" + key.
SERVICES = [
    # key, services/ folder, row name in docs/ARCHITECTURE.md "Ports", config file stem
    ("sensing", "sensing", "sensing", "sensing"),
    ("vehicle-detection", "vehicle_detection", "vehicle detection", "vehicle_detection"),
    ("inventory-mapping", "inventory_mapping", "inventory mapping", "inventory_mapping"),
    ("navigation", "navigation", "navigation", "navigation"),
    ("speech-intent", "speech_intent", "speech intent", "speech_intent"),
]
SIM = "sim"
# Fields of a container config that legitimately differ from services/NAME/config/default.pbtxt.
ADDRESS_FIELDS_RE = re.compile(r"(_address|database_path)$")
DB_DIR = "/var/lib/rackscan"
# Packages every debian:12-slim image already has (Essential/required), so not listed per stage.
BASE_IMAGE_PACKAGES = {"libc6", "libgcc-s1"}


class Checker:
    def __init__(self):
        self.failures = []

    def check(self, ok, message):
        if not ok:
            self.failures.append(message)
            print("FAIL: " + message)
        return ok

    def finish(self, what):
        if self.failures:
            print(f"{what}: {len(self.failures)} failure(s)")
            return 1
        print(f"{what}: ok")
        return 0


def skip(reason):
    print("SKIP: " + reason)
    sys.exit(SKIP)


def need_yaml():
    try:
        import yaml  # noqa: F401
    except ImportError:
        skip("python3-yaml is not installed (apt-get install -y python3-yaml)")
    import yaml
    return yaml


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


# ---------------------------------------------------------------- parsing helpers

def parse_arch_ports(root):
    """{'sensing': (50051, 9151), ...} from the Ports table of docs/ARCHITECTURE.md."""
    text = read(os.path.join(root, "docs", "ARCHITECTURE.md"))
    section = text.split("### Ports", 1)[1].split("\n#", 1)[0]
    ports = {}
    for m in re.finditer(r"^\|\s*([a-z ]+?)\s*\|\s*[\d.]+:(\d+)\s*\|\s*[\d.]+:(\d+)\s*\|", section, re.M):
        ports[m.group(1)] = (int(m.group(2)), int(m.group(3)))
    return ports


def parse_pbtxt(text):
    """Flat {'server.listen_address': '127.0.0.1:50051', 'max_points': '524288', ...} of a text proto."""
    fields, stack = {}, []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip() if not raw.strip().startswith("#") else ""
        if not line:
            continue
        if line.endswith("{"):
            stack.append(line[:-1].strip())
        elif line == "}":
            stack.pop()
        else:
            key, _, value = line.partition(":")
            fields[".".join(stack + [key.strip()])] = value.strip().strip('"')
    return fields


def port_of(address):
    return int(address.rsplit(":", 1)[1])


def parse_dockerfile(path):
    """{stage: [(INSTRUCTION, args), ...]} with line continuations joined and comments dropped."""
    lines, current = [], ""
    for raw in read(path).splitlines():
        if raw.strip().startswith("#") and not current:
            continue
        current += raw.rstrip("\\").strip() + " " if raw.endswith("\\") else raw.strip()
        if not raw.endswith("\\"):
            if current.strip():
                lines.append(current.strip())
            current = ""
    stages, stage = {}, None
    for line in lines:
        instr, _, args = line.partition(" ")
        instr = instr.upper()
        if instr == "FROM":
            m = re.search(r"\s+AS\s+(\S+)", args, re.I)
            stage = m.group(1) if m else args.split()[0]
            stages[stage] = [(instr, args)]
        elif stage is not None:
            stages[stage].append((instr, args))
    return stages


def apt_packages(run_args):
    """Package names of every `apt-get install` in a RUN line."""
    names = []
    for part in re.split(r"&&|;|\|\|", run_args):
        words = part.split()
        if len(words) >= 2 and words[0] == "apt-get" and "install" in words:
            after = words[words.index("install") + 1:]
            names += [w for w in after if not w.startswith("-") and not w.startswith("$")]
    return names


def dockerfiles(root):
    out = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(root, "deploy")):
        dirnames[:] = [d for d in dirnames if d != "node_modules"]
        out += [os.path.join(dirpath, f) for f in filenames
                if f == "Dockerfile" or (f.startswith("Dockerfile") and not f.endswith(".dockerignore"))]
    return sorted(out)


def stage_packages(stages, name):
    pkgs = set()
    chain = [name]
    while chain:
        s = chain.pop()
        for instr, args in stages.get(s, []):
            if instr == "FROM" and args.split()[0] in stages:
                chain.append(args.split()[0])
            if instr == "RUN":
                pkgs.update(apt_packages(args))
    return pkgs


def json_list(args):
    import json
    return json.loads(args)


# ---------------------------------------------------------------- checks

def check_compose(root, c):
    yaml = need_yaml()
    path = os.path.join(root, "deploy", "compose.yaml")
    doc = yaml.safe_load(read(path))
    services = doc.get("services", {})
    expected = [s[0] for s in SERVICES] + [SIM]
    c.check(sorted(services) == sorted(expected), f"compose services {sorted(services)} != {sorted(expected)}")
    for name, svc in services.items():
        hc = svc.get("healthcheck") or {}
        c.check(bool(hc.get("test")), f"compose service {name} has no healthcheck test")
        if name != "sensing":
            deps = svc.get("depends_on") or {}
            c.check(isinstance(deps, dict) and deps, f"compose service {name} has no depends_on mapping")
            for dep, spec in (deps.items() if isinstance(deps, dict) else []):
                c.check(dep in services, f"compose {name} depends on unknown service {dep}")
                c.check((spec or {}).get("condition") == "service_healthy",
                        f"compose {name} -> {dep} is not condition: service_healthy")
        # A read-only root needs a writable /tmp: the speech recognizer writes its dictionary there, SQLite its
        # temporary files. Without it speech-intent reported SERVING and failed every audio request.
        if svc.get("read_only"):
            c.check("/tmp" in (svc.get("tmpfs") or []), f"compose service {name} is read_only without tmpfs: [/tmp]")
        build = svc.get("build") or {}
        c.check(build.get("target") == name, f"compose {name} builds target {build.get('target')}, expected {name}")
        c.check(os.path.isfile(os.path.join(root, "deploy", build.get("context", "."), build.get("dockerfile", ""))),
                f"compose {name} names a Dockerfile that does not exist")
    inv = services.get("inventory-mapping", {})
    volumes = doc.get("volumes") or {}
    mounts = [v for v in inv.get("volumes", []) if isinstance(v, str)]
    named = [m.split(":")[0] for m in mounts if m.split(":")[1] == DB_DIR]
    c.check(len(named) == 1 and named[0] in volumes,
            f"compose inventory-mapping must mount a named volume (top-level volumes) at {DB_DIR}")
    # Services must not be started before what they call is up (a cycle would deadlock `compose up`).
    seen, order = set(), []

    def visit(n, path=()):
        c.check(n not in path, f"compose depends_on cycle through {n}")
        if n in seen or n in path:
            return
        for d in (services.get(n, {}).get("depends_on") or {}):
            visit(d, path + (n,))
        seen.add(n)
        order.append(n)
    for n in services:
        visit(n)
    compose_tool = shutil.which("docker-compose")
    if compose_tool:
        r = subprocess.run([compose_tool, "-f", path, "config", "-q"], capture_output=True, text=True)
        c.check(r.returncode == 0, f"docker-compose config rejected {path}: {r.stderr.strip()}")
    else:
        print("note: docker-compose not installed; parsed with python3-yaml only")
    return c.finish("compose")


def render_kustomize(root):
    kubectl = shutil.which("kubectl")
    if not kubectl:
        skip("kubectl (with kustomize) is not installed")
    r = subprocess.run([kubectl, "kustomize", os.path.join(root, "deploy", "k8s")], capture_output=True, text=True)
    return r


def check_kustomize(root, c):
    yaml = need_yaml()
    r = render_kustomize(root)
    if not c.check(r.returncode == 0, f"kubectl kustomize deploy/k8s failed: {r.stderr.strip()}"):
        return c.finish("kustomize")
    objects = [o for o in yaml.safe_load_all(r.stdout) if o]
    by = {(o["kind"], o["metadata"]["name"]): o for o in objects}
    for key, *_ in SERVICES + [(SIM,)]:
        dep = by.get(("Deployment", key))
        if not c.check(dep is not None, f"k8s: no Deployment {key}"):
            continue
        spec = dep["spec"]["template"]["spec"]
        c.check(spec.get("securityContext", {}).get("runAsNonRoot") is True, f"k8s {key}: runAsNonRoot not true")
        for ctr in spec["containers"]:
            sc = ctr.get("securityContext", {})
            c.check(sc.get("readOnlyRootFilesystem") is True, f"k8s {key}: readOnlyRootFilesystem not true")
            c.check(sc.get("allowPrivilegeEscalation") is False, f"k8s {key}: allowPrivilegeEscalation not false")
            c.check(sc.get("capabilities", {}).get("drop") == ["ALL"], f"k8s {key}: capabilities do not drop ALL")
            res = ctr.get("resources", {})
            for kind in ("requests", "limits"):
                c.check({"cpu", "memory"} <= set(res.get(kind, {})), f"k8s {key}: resources.{kind} needs cpu+memory")
            if key == SIM:
                c.check("livenessProbe" in ctr, "k8s sim: no livenessProbe")
                continue
            for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
                c.check("grpc" in ctr.get(probe, {}), f"k8s {key}: {probe} is not a native grpc probe")
        if key != SIM:
            c.check(("Service", key) in by, f"k8s: no Service {key}")
    inv = by.get(("Deployment", "inventory-mapping"))
    if inv:
        c.check(inv["spec"].get("replicas") == 1, "k8s inventory-mapping: replicas must be 1")
        c.check(inv["spec"].get("strategy", {}).get("type") == "Recreate", "k8s inventory-mapping: strategy not Recreate")
        spec = inv["spec"]["template"]["spec"]
        claims = {v["name"]: v["persistentVolumeClaim"]["claimName"] for v in spec.get("volumes", [])
                  if "persistentVolumeClaim" in v}
        mounted = [m["name"] for m in spec["containers"][0].get("volumeMounts", []) if m["mountPath"] == DB_DIR]
        c.check(len(mounted) == 1 and mounted[0] in claims, f"k8s inventory-mapping: no PVC mounted at {DB_DIR}")
        for claim in claims.values():
            c.check(("PersistentVolumeClaim", claim) in by, f"k8s: PVC {claim} is used but not defined")
    return c.finish("kustomize")


def apt_lists_present():
    lists = "/var/lib/apt/lists"
    return os.path.isdir(lists) and any(f.endswith("_Packages") or "_Packages" in f for f in os.listdir(lists))


def check_apt(root, c):
    if not shutil.which("apt-cache"):
        skip("apt-cache is not available")
    if not apt_lists_present():
        skip("no local apt package lists (/var/lib/apt/lists); run apt-get update once")
    names = set()
    for path in dockerfiles(root):
        for stage in parse_dockerfile(path).values():
            for instr, args in stage:
                if instr == "RUN":
                    names.update(apt_packages(args))
    deps = read(os.path.join(root, "deploy", "install_deps.sh"))
    block = deps.split("PACKAGES=(", 1)[1].split("\n)", 1)[0]
    names.update(w for line in block.splitlines() for w in line.split("#", 1)[0].split())
    c.check(len(names) > 0, "no apt packages found in deploy/ Dockerfiles")
    # One apt-cache call (each call loads the whole cache): it prints a record per known name, an error per other.
    r = subprocess.run(["apt-cache", "show", "--no-all-versions"] + sorted(names), capture_output=True, text=True)
    known = set(re.findall(r"^Package: (\S+)$", r.stdout, re.M))
    for name in sorted(names):
        c.check(name in known, f"apt package {name} is unknown to apt-cache")
    print(f"checked {len(names)} apt package names")
    return c.finish("apt")


def executable_defined(root, folder, binary):
    for dirpath, _, filenames in os.walk(os.path.join(root, "services", folder)):
        if "CMakeLists.txt" in filenames:
            if re.search(r"rackscan_add_executable\(\s*" + re.escape(binary) + r"\b",
                         read(os.path.join(dirpath, "CMakeLists.txt"))):
                return True
    return False


def check_consistency(root, c):
    yaml = need_yaml()
    arch = parse_arch_ports(root)
    stages = parse_dockerfile(os.path.join(root, "deploy", "docker", "Dockerfile"))
    compose = yaml.safe_load(read(os.path.join(root, "deploy", "compose.yaml")))["services"]
    k8s = {}
    k8s_dir = os.path.join(root, "deploy", "k8s", "base")
    for f in os.listdir(k8s_dir):
        if f.endswith(".yaml") and f != "kustomization.yaml":
            for o in yaml.safe_load_all(read(os.path.join(k8s_dir, f))):
                if o:
                    k8s[(o["kind"], o["metadata"]["name"])] = o
    grpc_port = {}
    for key, folder, arch_name, stem in SERVICES:
        binary = "rackscan-" + key
        if not c.check(arch_name in arch, f"docs/ARCHITECTURE.md Ports has no row '{arch_name}'"):
            continue
        grpc, metrics = arch[arch_name]
        grpc_port[key] = grpc
        c.check(executable_defined(root, folder, binary),
                f"{binary}: no rackscan_add_executable({binary} ...) under services/{folder}/")
        default_path = os.path.join(root, "services", folder, "config", "default.pbtxt")
        deploy_cfg = parse_pbtxt(read(os.path.join(root, "deploy", "config", stem + ".pbtxt")))
        c.check(deploy_cfg.get("server.listen_address") == f"0.0.0.0:{grpc}",
                f"deploy/config/{stem}.pbtxt listen_address != 0.0.0.0:{grpc}")
        c.check(deploy_cfg.get("server.metrics_address") == f"0.0.0.0:{metrics}",
                f"deploy/config/{stem}.pbtxt metrics_address != 0.0.0.0:{metrics}")
        if os.path.isfile(default_path):
            default = parse_pbtxt(read(default_path))
            c.check(port_of(default.get("server.listen_address", ":0")) == grpc,
                    f"{default_path}: gRPC port differs from docs/ARCHITECTURE.md ({grpc})")
            c.check(port_of(default.get("server.metrics_address", ":0")) == metrics,
                    f"{default_path}: metrics port differs from docs/ARCHITECTURE.md ({metrics})")
            for field in set(default) | set(deploy_cfg):
                if not ADDRESS_FIELDS_RE.search(field):
                    c.check(default.get(field) == deploy_cfg.get(field),
                            f"deploy/config/{stem}.pbtxt {field}={deploy_cfg.get(field)!r} but default.pbtxt has "
                            f"{default.get(field)!r}")
                elif field in default and not field.startswith("server."):
                    c.check(field in deploy_cfg, f"deploy/config/{stem}.pbtxt lacks {field} (a loopback default "
                            "would not reach its peer in a container)")
        else:
            print(f"note: {default_path} does not exist yet; checked {stem} against docs/ARCHITECTURE.md only")
        # Dockerfile stage
        stage = stages.get(key)
        if c.check(stage is not None, f"Dockerfile has no stage '{key}'"):
            instr = {}
            for i, a in stage:
                instr.setdefault(i, []).append(a)
            c.check(sorted(int(p) for a in instr.get("EXPOSE", []) for p in a.split()) == sorted([grpc, metrics]),
                    f"Dockerfile {key}: EXPOSE != {grpc} {metrics}")
            entry = json_list(instr.get("ENTRYPOINT", ["[]"])[-1])
            c.check(entry[:1] == [binary], f"Dockerfile {key}: ENTRYPOINT runs {entry[:1]}, expected {binary}")
            c.check(flag(entry, "--listen") == f"0.0.0.0:{grpc}", f"Dockerfile {key}: --listen != 0.0.0.0:{grpc}")
            c.check(flag(entry, "--metrics") == f"0.0.0.0:{metrics}", f"Dockerfile {key}: --metrics wrong")
            c.check(flag(entry, "--config") == f"/etc/rackscan/{stem}.pbtxt", f"Dockerfile {key}: --config wrong")
            hc = " ".join(instr.get("HEALTHCHECK", []))
            c.check(f'"rackscan-probe", "--address", "127.0.0.1:{grpc}"' in hc,
                    f"Dockerfile {key}: HEALTHCHECK does not probe 127.0.0.1:{grpc} with rackscan-probe")
            copies = " ".join(instr.get("COPY", []))
            c.check(f"/src/build/bin/{binary} /usr/local/bin/{binary}" in copies, f"Dockerfile {key}: binary not copied")
            c.check(f"/src/deploy/config/{stem}.pbtxt /etc/rackscan/{stem}.pbtxt" in copies,
                    f"Dockerfile {key}: config not copied")
            c.check(any(a.startswith("10001") for a in instr.get("USER", [])), f"Dockerfile {key}: no non-root USER")
            build_run = " ".join(a for i, a in stages.get("build", []) if i == "RUN")
            c.check(re.search(r"--target[^&]*\b" + re.escape(binary) + r"\b", build_run) is not None,
                    f"Dockerfile build stage does not build {binary}")
        # compose
        svc = compose.get(key, {})
        c.check(sorted(svc.get("ports", [])) == sorted([f"127.0.0.1:{grpc}:{grpc}", f"127.0.0.1:{metrics}:{metrics}"]),
                f"compose {key}: ports {svc.get('ports')} do not publish {grpc}/{metrics}")
        c.check(svc.get("healthcheck", {}).get("test") == ["CMD", "rackscan-probe", "--address", f"127.0.0.1:{grpc}"],
                f"compose {key}: healthcheck does not probe 127.0.0.1:{grpc}")
        # k8s
        dep = k8s.get(("Deployment", key))
        if c.check(dep is not None, f"k8s base has no Deployment {key}"):
            ctr = dep["spec"]["template"]["spec"]["containers"][0]
            c.check(ctr.get("command") == [binary], f"k8s {key}: command {ctr.get('command')} != [{binary}]")
            c.check(flag(ctr.get("args", []), "--listen") == f"0.0.0.0:{grpc}", f"k8s {key}: --listen wrong")
            c.check(flag(ctr.get("args", []), "--metrics") == f"0.0.0.0:{metrics}", f"k8s {key}: --metrics wrong")
            c.check(ctr.get("image") == f"{binary}:latest", f"k8s {key}: image {ctr.get('image')} != compose's")
            c.check(svc.get("image") == f"{binary}:latest", f"compose {key}: image {svc.get('image')} != {binary}:latest")
            c.check(sorted(p["containerPort"] for p in ctr.get("ports", [])) == sorted([grpc, metrics]),
                    f"k8s {key}: containerPorts wrong")
            for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
                c.check(ctr.get(probe, {}).get("grpc", {}).get("port") == grpc, f"k8s {key}: {probe} grpc port != {grpc}")
        ksvc = k8s.get(("Service", key))
        if c.check(ksvc is not None, f"k8s base has no Service {key}"):
            c.check(sorted(p["port"] for p in ksvc["spec"]["ports"]) == sorted([grpc, metrics]),
                    f"k8s Service {key}: ports wrong")
    # Peer addresses in the container configs name a real service and its gRPC port.
    for key, folder, _, stem in SERVICES:
        cfg = parse_pbtxt(read(os.path.join(root, "deploy", "config", stem + ".pbtxt")))
        for field, value in cfg.items():
            if field.endswith("_address") and not field.startswith("server."):
                host, _, port = value.rpartition(":")
                c.check(host in grpc_port and grpc_port[host] == int(port),
                        f"deploy/config/{stem}.pbtxt {field}={value} is not SERVICE:GRPC_PORT of a known service")
        if "database_path" in cfg:
            c.check(os.path.dirname(cfg["database_path"]) == DB_DIR, f"{stem}: database_path not under {DB_DIR}")
    # The simulator: its flags exist and point at sensing / navigation.
    sim_src = read(os.path.join(root, "services", "simulator", "vehicle", "sim_vehicle_main.cc"))
    c.check(executable_defined(root, "simulator", "rackscan-sim"), "rackscan-sim: no rackscan_add_executable")
    stage = stages.get(SIM, [])
    entry = json_list(([a for i, a in stage if i == "ENTRYPOINT"] or ["[]"])[-1])
    args = entry + compose.get(SIM, {}).get("command", [])
    c.check(entry[:1] == ["rackscan-sim"], "Dockerfile sim: ENTRYPOINT is not rackscan-sim")
    for a in args:
        if a.startswith("--"):
            name = a[2:].split("=")[0]
            c.check(re.search(r"ABSL_FLAG\([\w:]+, " + re.escape(name) + r",", sim_src) is not None,
                    f"rackscan-sim has no flag --{name}")
    c.check(flag(args, "--sensing") == f"sensing:{grpc_port.get('sensing')}", "sim: --sensing is not sensing:PORT")
    c.check(flag(args, "--navigation") == f"navigation:{grpc_port.get('navigation')}",
            "sim: --navigation is not navigation:PORT")
    return c.finish("consistency")


def flag(args, name):
    for i, a in enumerate(args):
        if a == name and i + 1 < len(args):
            return args[i + 1]
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return None


_DPKG_OWNER_CACHE = {}


def dpkg_owner(path):
    """The Debian package owning `path`, or None; cached, since every binary shares most libraries and each
    `dpkg -S` reads the whole package database."""
    if path not in _DPKG_OWNER_CACHE:
        r = subprocess.run(["dpkg", "-S", path], capture_output=True, text=True)
        _DPKG_OWNER_CACHE[path] = r.stdout.split(":", 1)[0].strip() if r.returncode == 0 else None
    return _DPKG_OWNER_CACHE[path]


def needed_packages(binary):
    """Debian packages owning the binary's direct DT_NEEDED libraries (as resolved by ldd here)."""
    needed = re.findall(r"\(NEEDED\).*\[(.+?)\]", subprocess.run(["readelf", "-d", binary], capture_output=True,
                                                                 text=True).stdout)
    resolved = {}
    for line in subprocess.run(["ldd", binary], capture_output=True, text=True).stdout.splitlines():
        m = re.match(r"\s*(\S+) => (\S+)", line)
        if m:
            resolved[m.group(1)] = m.group(2)
            continue
        # The dynamic loader is listed by its path alone ("/lib64/ld-linux-x86-64.so.2 (0x...)"); a binary
        # names it in DT_NEEDED when it uses the loader's own symbols (a thread's TLS, for one).
        m = re.match(r"\s*(/\S+) \(0x", line)
        if m:
            resolved.setdefault(os.path.basename(m.group(1)), m.group(1))
    pkgs, unknown = set(), []
    for lib in needed:
        path = resolved.get(lib)
        owner = None
        if path and path != "not":
            real = os.path.realpath(path)
            candidates = {path, real}
            for p in list(candidates):  # usrmerge: dpkg may know /lib/... or /usr/lib/...
                candidates.add(p[4:] if p.startswith("/usr/") else "/usr" + p)
            for p in sorted(candidates):
                owner = dpkg_owner(p)
                if owner:
                    break
        if owner:
            pkgs.add(owner)
        else:
            unknown.append(lib)
    return pkgs, unknown


def check_runtime_libs(root, bin_dir, c):
    for tool in ("readelf", "ldd", "dpkg"):
        if not shutil.which(tool):
            skip(f"{tool} is not available")
    stages = parse_dockerfile(os.path.join(root, "deploy", "docker", "Dockerfile"))
    checked = 0
    for key in [s[0] for s in SERVICES] + [SIM, "runtime-base"]:
        binary = "rackscan-probe" if key == "runtime-base" else "rackscan-" + key
        path = os.path.join(bin_dir, binary)
        if not os.path.isfile(path):
            print(f"note: {path} not built; its runtime packages are not checked")
            continue
        checked += 1
        pkgs, unknown = needed_packages(path)
        listed = stage_packages(stages, key) | BASE_IMAGE_PACKAGES
        c.check(not unknown, f"{binary}: libraries with no Debian owner (not installable by apt): {unknown}")
        missing = sorted(pkgs - listed)
        c.check(not missing, f"Dockerfile stage {key} lacks runtime packages of {binary}: {' '.join(missing)}")
        print(f"{binary}: needs {' '.join(sorted(pkgs))}")
    if checked == 0:
        skip(f"no rackscan binaries in {bin_dir}")
    return c.finish("runtime-libs")


def copy_inputs(root, dest):
    """Copies only the files the checks read (not the services' sources or weights) from root to dest."""
    wanted = [os.path.join("docs", "ARCHITECTURE.md"), os.path.join("deploy", "compose.yaml"),
              os.path.join("deploy", "install_deps.sh"),
              os.path.join("services", "simulator", "vehicle", "sim_vehicle_main.cc")]
    for top in (os.path.join("deploy", "docker"), os.path.join("deploy", "config"), os.path.join("deploy", "k8s"),
                "services"):
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, top)):
            dirnames[:] = [d for d in dirnames if d != "node_modules"]
            rel = os.path.relpath(dirpath, root)
            wanted += [os.path.join(rel, f) for f in filenames
                       if top != "services" or f == "CMakeLists.txt" or f.endswith(".pbtxt")]
    for rel in wanted:
        os.makedirs(os.path.dirname(os.path.join(dest, rel)), exist_ok=True)
        shutil.copy(os.path.join(root, rel), os.path.join(dest, rel))


def selftest(root, c):
    """The checks must catch a wrong port, a missing healthcheck and an unknown package."""
    need_yaml()
    mutations = [
        ("consistency", "deploy/compose.yaml", '"127.0.0.1:50053:50053"', '"127.0.0.1:50063:50053"'),
        ("compose", "deploy/compose.yaml", '      test: ["CMD", "rackscan-probe", "--address", "127.0.0.1:50052"]\n', ""),
        ("consistency", "deploy/docker/Dockerfile", "EXPOSE 50054 9154", "EXPOSE 50054 9999"),
        ("consistency", "deploy/k8s/base/navigation.yaml", "grpc: { port: 50054 }", "grpc: { port: 50055 }"),
        ("apt", "deploy/docker/Dockerfile", "libsqlite3-0 ", "libsqlite3-0 librackscan-does-not-exist "),
    ]
    if not apt_lists_present() or not shutil.which("apt-cache"):
        mutations = [m for m in mutations if m[0] != "apt"]
    for check, rel, old, new in mutations:
        with tempfile.TemporaryDirectory() as tmp:
            copy_inputs(root, tmp)
            text = read(os.path.join(tmp, rel))
            if not c.check(old in text, f"selftest: '{old.strip()}' not found in {rel}"):
                continue
            with open(os.path.join(tmp, rel), "w", encoding="utf-8") as f:
                f.write(text.replace(old, new, 1))
            r = subprocess.run([sys.executable, __file__, "--root", tmp, check], capture_output=True, text=True)
            c.check(r.returncode == 1, f"selftest: {check} did not fail (rc {r.returncode}) after editing {rel}: "
                    f"{old.strip()!r} -> {new.strip()!r}")
    return c.finish("selftest")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", required=True, help="repository root")
    parser.add_argument("--bin-dir", default=os.environ.get("RACKSCAN_BIN_DIR", ""), help="built binaries")
    parser.add_argument("check", choices=["compose", "kustomize", "apt", "consistency", "runtime-libs", "selftest"])
    args = parser.parse_args()
    root = os.path.abspath(args.root)
    c = Checker()
    if args.check == "compose":
        return check_compose(root, c)
    if args.check == "kustomize":
        return check_kustomize(root, c)
    if args.check == "apt":
        return check_apt(root, c)
    if args.check == "consistency":
        return check_consistency(root, c)
    if args.check == "runtime-libs":
        if not args.bin_dir:
            skip("no --bin-dir / RACKSCAN_BIN_DIR")
        return check_runtime_libs(root, args.bin_dir, c)
    return selftest(root, c)


if __name__ == "__main__":
    sys.exit(main())
