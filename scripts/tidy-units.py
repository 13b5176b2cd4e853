#!/usr/bin/env python3
"""Runs clang-tidy over the given sources, sharing one parse among the sources that compose.

Called by scripts/tidy (which finds the tools and the sources); not meant to be run alone:
  tidy-units.py CLANG_TIDY BUILD_DIR JOBS SOURCE...
Prints clang-tidy's output and, last, one line "tidy-units: RC DIAGNOSTICS UNITS RERUNS".

Why: clang-tidy 14 runs every matcher over the whole AST of a TU, the headers included
(libstdc++, gtest, json, spdlog, Bullet, Eigen). The project's code is a few per cent of
each TU; the rest is the same headers parsed and matched again for every source. So the
sources of one folder that share a compile command are checked as one TU ("unit"): their
texts pasted one after the other into one generated file, build/tidy-units/<folder>/N.cpp.
Pasted, not #included, so that the code stays in the main file, as it is when the source
is checked alone: misc-unused-alias-decls (and any check like it) looks at the main file
only. Between two sources the unit #undefs every macro the first defined and #defines a
marker (which clears readability-duplicate-include's list, as a new file would). The
folder's .clang-tidy files are copied beside the units, so a unit gets the configuration
its sources get (tests/.clang-tidy for tests/); a quoted #include is resolved from the
source's folder (-iquote).

A unit is only a fast path: if its run has any diagnostic, or fails, its sources are
checked again one by one and only those runs are reported, so a diagnostic always names
the real file and line, and a unit can never add a diagnostic (a redeclaration seen across
two sources, two anonymous-namespace helpers of the same name that do not compile
together). A unit could hide one only through a check whose verdict on one declaration
depends on other code of the TU that can see more in a unit. Of the checks of .clang-tidy
those are bugprone-signal-handler (a handler's callee without a body is reported; in a
unit the body may be there) and bugprone-forward-declaration-namespace (an unused forward
declaration; in a unit another source may define or use it): a source that calls signal()
or forward-declares a class is checked alone. (A forward declaration in a project header
that only some sources of a unit use is the one case left; the check still sees it in
every unit and alone-checked source that includes the header.)
"""
import concurrent.futures
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile

# A unit larger than this is split: two jobs keep both cores busy to the end.
MAX_UNIT = 6
ALONE = re.compile(
    r"(?<![\w.>])(?:std)?::signal\s*\(|(?<![\w.>:])signal\s*\(|"
    r"^\s*(?:template\s*<[^;{]*>\s*)?(?:class|struct|union)\s+\w+\s*;",
    re.M)
DIAG = re.compile(r"^[^ ].*:[0-9]+:[0-9]+: (warning|error): ", re.M)
GENERATED = re.compile(r"^[0-9]+ warnings? generated\.\n", re.M)
ANSI = re.compile(r"\x1b\[[0-9;]*m")
WORD = re.compile(r"\b[A-Za-z_]\w*\b")
DEFINE = re.compile(r"^\s*#\s*define\s+(\w+)", re.M)
# A name declared at the top of a namespace-{ } region (clang-format does not indent a
# namespace's body), or static or const at namespace scope (internal linkage): a source's own.
LOCAL_NAME = re.compile(r"^(?:(?:class|struct|union|enum(?:\s+class)?)\s+(\w+)|using\s+(\w+)\s*=|"
                        r"(?!namespace\b|using\b|template\b|TEST|return\b)[A-Za-z_][^;(={]*?\b(\w+)\s*[(={;\[])")


def local_names(text):
    """The names a source keeps to itself (an anonymous namespace's, static and const ones)."""
    names, anonymous = set(), False
    for line in text.splitlines():
        if re.match(r"namespace\s*\{", line):
            anonymous = True
        elif anonymous and line.startswith("}"):
            anonymous = False
        elif anonymous or line.startswith(("static ", "constexpr ", "const ")):
            match = LOCAL_NAME.match(line)
            if match:
                names.add(next(g for g in match.groups() if g))
    return names


def command_key(entry, path):
    args = entry.get("arguments") or shlex.split(entry["command"])
    out, skip = [], False
    for arg in args:
        if skip:
            skip = False
        elif arg == "-o":
            skip = True
        elif arg != "-c" and os.path.realpath(os.path.join(entry["directory"], arg)) != path:
            out.append(arg)
    return out


def main():
    clang_tidy, build_dir, jobs = sys.argv[1], sys.argv[2], int(sys.argv[3])
    sources = sys.argv[4:]
    root = os.getcwd()
    build = os.path.realpath(build_dir)
    db = json.load(open(os.path.join(build_dir, "compile_commands.json")))
    entries = {}
    for entry in db:
        path = os.path.realpath(os.path.join(entry["directory"], entry["file"]))
        entries.setdefault(path, entry)

    # One folder per run (two runs on one build do not meet), removed at the end.
    unit_dir = tempfile.mkdtemp(prefix="tidy-units.", dir=build)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        check(clang_tidy, build_dir, jobs, sources, root, build, entries, unit_dir)
    finally:
        shutil.rmtree(unit_dir, ignore_errors=True)


def check(clang_tidy, build_dir, jobs, sources, root, build, entries, unit_dir):
    # The configuration files of the checkout, mirrored: a unit in tidy-units/<folder>/
    # finds the same .clang-tidy files, walking up, as a source in <folder>/.
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames
                       if not d.startswith(".") and os.path.realpath(os.path.join(dirpath, d)) != build]
        if ".clang-tidy" in filenames:
            rel = os.path.relpath(dirpath, root)
            os.makedirs(os.path.join(unit_dir, rel), exist_ok=True)
            shutil.copy(os.path.join(dirpath, ".clang-tidy"), os.path.join(unit_dir, rel, ".clang-tidy"))

    groups, alone = {}, []
    for path in sources:
        entry = entries[path]
        text = open(path, encoding="utf-8", errors="replace").read()
        if ALONE.search(text):
            alone.append(path)
            continue
        key = (entry["directory"], tuple(command_key(entry, path)), os.path.dirname(path))
        groups.setdefault(key, []).append(path)

    work = [("file", [path]) for path in alone]
    unit_db = []
    for (directory, args, folder), paths in groups.items():
        if len(paths) == 1:
            work.append(("file", paths))
            continue
        # Greedy: each source into the first unit that has room, where no source uses a name
        # that another keeps to itself (a clash, or -Wshadow across two sources).
        units = []
        for path in paths:
            text = open(path, encoding="utf-8", errors="replace").read()
            names, words = local_names(text), set(WORD.findall(text))
            for unit in units:
                if len(unit[0]) < MAX_UNIT and not unit[1] & words and not names & unit[2]:
                    unit[0].append(path)
                    unit[1].update(names)
                    unit[2].update(words)
                    break
            else:
                units.append(([path], set(names), words))
        for members, _, _ in units:
            if len(members) == 1:
                work.append(("file", members))
                continue
            rel = os.path.relpath(folder, root)
            os.makedirs(os.path.join(unit_dir, rel), exist_ok=True)
            unit = os.path.join(unit_dir, rel, f"unit{len(unit_db)}.cpp")
            with open(unit, "w", encoding="utf-8") as out:
                out.write("// Generated by scripts/tidy (tidy-units.py): "
                          + " ".join(os.path.relpath(p, root) for p in members) + "\n")
                line, starts = 2, []
                for n, path in enumerate(members):
                    text = open(path, encoding="utf-8", errors="replace").read()
                    if not text.endswith("\n"):
                        text += "\n"
                    starts.append((line, path))
                    out.write(text)
                    macros = sorted(set(DEFINE.findall(text)))
                    line += text.count("\n") + len(macros) + 1
                    for macro in macros:
                        out.write(f"#undef {macro}\n")
                    out.write(f"#define HANNIBAL_TIDY_UNIT_SOURCE_{n + 1}\n")
            unit_db.append({"directory": directory, "file": unit,
                            "arguments": list(args[:1]) + ["-iquote", folder] + list(args[1:]) + ["-c", unit]})
            work.append(("unit", members, unit, starts))
    with open(os.path.join(unit_dir, "compile_commands.json"), "w") as out:
        json.dump(unit_db, out, indent=1)

    def run(item):
        if item[0] == "unit":
            cmd = [clang_tidy, "-p", unit_dir, "--quiet", item[2]]
        else:
            cmd = [clang_tidy, "-p", build_dir, "--quiet", item[1][0]]
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              errors="replace")
        return item, proc.returncode, proc.stdout

    # Units first (the costliest), then the single sources.
    work.sort(key=lambda item: (item[0] != "unit", -len(item[1])))
    rc, diagnostics, reruns = 0, 0, 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        pending = {pool.submit(run, item) for item in work}
        while pending:
            done, pending = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for future in done:
                item, code, output = future.result()
                found = len(DIAG.findall(ANSI.sub("", output)))
                if item[0] == "unit":
                    if code == 0 and found == 0:
                        continue
                    first = re.search(re.escape(item[2]) + r":([0-9]+):([0-9]+): (.*)", ANSI.sub("", output))
                    where = ""
                    if first:  # the unit's line back to its source's
                        start, path = [s for s in item[3] if s[0] <= int(first.group(1))][-1]
                        where = (f"; first: {os.path.relpath(path, root)}:{int(first.group(1)) - start + 1}:"
                                 f"{first.group(2)}: {first.group(3)[:160]}")
                    print(f"tidy: {' '.join(os.path.relpath(p, root) for p in item[1])}: checked again one "
                          f"by one (as one TU: {found} diagnostics, exit {code}{where})", flush=True)
                    reruns += len(item[1])
                    for path in item[1]:
                        pending.add(pool.submit(run, ("file", [path])))
                    continue
                output = GENERATED.sub("", output)
                if output.strip():
                    print(output, end="" if output.endswith("\n") else "\n", flush=True)
                diagnostics += found
                if code != 0:
                    rc = 1
    print(f"tidy-units: {rc} {diagnostics} {len(unit_db)} {reruns}")


if __name__ == "__main__":
    main()
