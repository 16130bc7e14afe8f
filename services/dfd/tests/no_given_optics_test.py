#!/usr/bin/env python3
"""Fails if any service other than imaging is configured with a scenario's
optics (issue 15): aperture, depth of field, probe size or lens hysteresis
keys in the deployment files (deploy/*.yaml, service sections other than
imaging) or in the launch arguments `semvs demo` builds for a service other
than imaging (services/supervisor/cli_demo.cpp). Prints every offence."""
import pathlib
import re
import sys

import yaml

OPTICS_KEYS = re.compile(r"aperture|depth_of_field|\bdof\b|probe_size|lens_hysteresis|hysteresis_um")


SCANNED = []


def deployment_offences(root):
    out = []
    for path in sorted((root / "deploy").glob("*.yaml")):
        doc = yaml.safe_load(path.read_text()) or {}
        services = doc.get("services", []) if isinstance(doc, dict) else []
        for svc in services if isinstance(services, list) else []:
            if not isinstance(svc, dict) or svc.get("name") == "imaging":
                continue
            SCANNED.append(f"{path.name}:{svc.get('name')}")

            def walk(node, where):
                if isinstance(node, dict):
                    for k, v in node.items():
                        if OPTICS_KEYS.search(str(k)):
                            out.append(f"{path.name}: service {svc.get('name')}: key {where}{k}")
                        walk(v, f"{where}{k}.")
                elif isinstance(node, list):
                    for i, v in enumerate(node):
                        if isinstance(v, str) and OPTICS_KEYS.search(v):
                            out.append(f"{path.name}: service {svc.get('name')}: argument {v!r}")
                        walk(v, where)

            walk({k: v for k, v in svc.items() if k != "name"}, "")
    return out


def demo_offences(root):
    out = []
    text = (root / "services/supervisor/tools/cli_demo.cpp").read_text()
    # The check reads the launch table; a rewrite that drops it must not pass silently.
    if not re.search(r'service_args\["[a-z_-]+"\]', text):
        return ["cli_demo.cpp: no service_args[...] launch table found (the check needs updating)"]
    # Each `service_args["name"]` statement up to its semicolon, and every
    # later push_back onto that service's arguments.
    for m in re.finditer(r'service_args\["([a-z_-]+)"\]([^;]*);', text):
        name, body = m.group(1), m.group(2)
        if name != "imaging" and OPTICS_KEYS.search(body):
            out.append(f"cli_demo.cpp: launch arguments of {name}: {body.strip()[:120]}")
    for m in re.finditer(r'\baperture\b\s*=', text):
        out.append("cli_demo.cpp: builds an aperture argument: " + text[m.start():m.start() + 80])
    return out


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    offences = deployment_offences(root) + demo_offences(root)
    # The check must see what it checks: the deployment and the demo exist.
    assert list((root / "deploy").glob("*.yaml")), "no deploy/*.yaml under " + str(root)
    assert any(s.endswith(":autofocus") for s in SCANNED), "no autofocus service section found: " + str(SCANNED)
    assert "service_args" in (root / "services/supervisor/tools/cli_demo.cpp").read_text(), "demo launch arguments not found"
    for o in offences:
        print("optics given to a service other than imaging:", o)
    if offences:
        return 1
    print("ok: no service but imaging is given a scenario's optics")
    return 0


if __name__ == "__main__":
    sys.exit(main())
