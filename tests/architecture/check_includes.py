#!/usr/bin/env python3
"""The module rule (docs/ARCHITECTURE.md): every #include "unfurl/<module>/..." in a module's
sources names a module below it, no file includes another module's src/ (or the internal Embree
target, outside the modules allowed to use it), and third-party headers appear only where they
may. Prints one line per violation and exits 1 if there is any.

Usage: check_includes.py REPO_ROOT | --self-test
"""
import re
import sys
from pathlib import Path

# Each module and the modules it may include (its own public headers always).
ALLOWED = {
    "lib": set(),
    "segment": {"core"},
    "volume": {"core"},
    "flatten": {"core", "segment"},
    "texture": {"core", "segment", "volume", "flatten"},
    "merge": {"core", "segment", "volume", "flatten", "texture"},
    "phantom": {"core", "segment", "volume", "flatten", "texture", "merge"},
    "capi": {"core", "segment", "volume", "flatten", "texture", "merge", "phantom"},
    "apps": {"core", "segment", "volume", "flatten", "texture", "merge", "phantom"},
}
# The header folder of each module: unfurl/<name>/ (lib's is unfurl/core/).
OWN = {"lib": "core", "capi": None, "apps": None}
# Who may include the internal Embree target's header.
EMBREE_USERS = {"segment", "texture"}
# Third-party headers and the modules whose .cpp files may include them (never public headers).
THIRD_PARTY = {
    r"openvdb/": {"volume"},
    r"embree3/": {"segment"},  # segment/embree/ only
    r"curl/": {"volume"},
    r"blosc\.h": {"volume"},
    r"zstd\.h": {"volume"},
    r"mpi\.h": {"apps"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')
SOURCES = (".cpp", ".hpp", ".h", ".c", ".inl")


def main(root: Path) -> int:
    problems = []
    for module, allowed in ALLOWED.items():
        folder = root / module
        if not folder.is_dir():
            continue
        own = OWN.get(module, module)
        for path in sorted(folder.rglob("*")):
            if path.suffix not in SOURCES or "build" in path.parts:
                continue
            rel = path.relative_to(root)
            public = "include" in rel.parts
            for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                m = INCLUDE.match(line)
                if not m:
                    continue
                target = m.group(1)
                where = f"{rel}:{number}: #include <{target}>"
                u = re.match(r"unfurl/([a-z_]+)/", target)
                if u and u.group(1) != own and u.group(1) not in allowed:
                    problems.append(f"{where}: {module}/ may not include unfurl/{u.group(1)}/ (above it or beside it)")
                if re.search(r"(^|/)(lib|segment|volume|flatten|texture|merge|phantom|capi)/src/", target):
                    problems.append(f"{where}: another module's src/ (use its public header or an internal target)")
                if target == "unfurl/unfurl.h" and module != "capi":
                    problems.append(f"{where}: the C API header is for capi/ only (no C++ module sees it)")
                if target.endswith("embree_scene.hpp") and module not in EMBREE_USERS:
                    problems.append(f"{where}: the internal Embree target is for {sorted(EMBREE_USERS)} only")
                for pattern, modules in THIRD_PARTY.items():
                    if re.match(pattern, target):
                        if module not in modules:
                            problems.append(f"{where}: {target} belongs inside {sorted(modules)}")
                        elif public:
                            problems.append(f"{where}: a third-party header in a public header")
                        elif pattern == r"embree3/" and "embree" not in rel.parts:
                            problems.append(f"{where}: Embree outside the internal target segment/embree/")
                if public and re.match(r"(tbb|oneapi|Eigen|cholmod|suitesparse)", target):
                    problems.append(f"{where}: a third-party header in a public header")
    for p in problems:
        print(p)
    print(f"{len(problems)} include rule violation(s)" if problems else "include rules: no violations")
    return 1 if problems else 0


def self_test() -> int:
    """The checker finds what it should: a tree with one violation of each kind, and a clean one."""
    import tempfile

    cases = {
        "volume/src/a.cpp": '#include "unfurl/segment/mesh.hpp"\n',  # beside it
        "flatten/src/b.cpp": '#include "unfurl/texture/render.hpp"\n',  # above it
        "texture/src/c.cpp": '#include "../../segment/src/mesh_topology.hpp"\n',  # another src/
        "merge/src/d.cpp": '#include "embree_scene.hpp"\n',  # the internal target
        "flatten/include/unfurl/flatten/e.hpp": "#include <tbb/parallel_for.h>\n",  # public header
        "texture/src/f.cpp": "#include <openvdb/openvdb.h>\n",  # OpenVDB outside volume/
        "merge/src/g.cpp": '#include "unfurl/unfurl.h"\n',  # the C API from a module
        "texture/src/ok.cpp": '#include "unfurl/flatten/flatten.hpp"\n#include "unfurl/texture/render.hpp"\n',
    }
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in cases.items():
            path = Path(tmp) / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        import contextlib
        import io

        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            code = main(Path(tmp))
    found = [line for line in out.getvalue().splitlines() if ": #include" in line]
    flagged = sorted({line.split(":")[0] for line in found})
    expected = sorted(n for n in cases if not n.endswith("ok.cpp"))
    if code != 1 or flagged != expected:
        print(f"self-test FAILED: exit {code}, flagged {flagged}, expected {expected}")
        return 1
    print(f"self-test: all {len(expected)} violations found, the clean file passed")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--self-test":
        sys.exit(self_test())
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else ".")))
