#!/usr/bin/env python3
"""Checks that folders, libraries and includes say the same thing (docs/DESIGN.md, "Layers").

Every library folder has a CMakeLists.txt whose add_library/add_executable names its target and
whose target_link_libraries lists the project libraries it uses. A file of a folder may include
only its own folder's headers and those of the libraries its target links, directly or through
theirs; and every project library a target links must be included by some file of its folder.
Includes name files from the repository root ("src/core/error.h"). Prints each fault on a line
and exits 1, or prints a summary and exits 0.

usage: check-layers.py REPO_ROOT
"""
import os
import re
import sys

FOLDERS = ["src/core", "src/dist", "src/model", "src/policy", "src/vision", "src/sim", "embeddings", "interp", "src/vla",
           "src/steer", "reports", "ui", "src/cli"]


def cmake_text(path):
    with open(path) as f:
        return re.sub(r"#[^\n]*", "", f.read())


def main(root):
    target_of, links = {}, {}
    for folder in FOLDERS:
        text = cmake_text(os.path.join(root, folder, "CMakeLists.txt"))
        made = re.findall(r"add_(?:library|executable)\(\s*(\w+)", text)
        if len(made) != 1:
            print(f"{folder}/CMakeLists.txt: expected one library or executable, found {made or 'none'}")
            return 1
        target_of[folder] = made[0]
        linked = []
        for args in re.findall(r"target_link_libraries\(\s*" + made[0] + r"\b([^)]*)\)", text):
            linked += args.split()
        links[folder] = linked
    folder_of = {t: f for f, t in target_of.items()}
    deps = {f: [folder_of[t] for t in links[f] if t in folder_of] for f in FOLDERS}

    def reach(folder, seen):
        for d in deps[folder]:
            if d not in seen:
                seen.add(d)
                reach(d, seen)
        return seen

    faults = []
    include = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
    for folder in FOLDERS:
        allowed = reach(folder, {folder})
        used = set()
        for name in sorted(os.listdir(os.path.join(root, folder))):
            if not name.endswith((".h", ".cpp")):
                continue
            path = os.path.join(folder, name)
            with open(os.path.join(root, path)) as f:
                text = f.read()
            for m in include.finditer(text):
                header = m.group(1)
                owner = next((f for f in FOLDERS if header.startswith(f + "/")), None)
                line = text.count("\n", 0, m.start()) + 1
                if owner is None:
                    if "/" in header:
                        faults.append(f"{path}:{line}: includes \"{header}\", which names no library folder from the root")
                    continue
                used.add(owner)
                if owner not in allowed:
                    faults.append(f"{path}:{line}: includes \"{header}\", but {target_of[folder]} does not link "
                                  f"{target_of[owner]} (directly or through its links)")
        for d in deps[folder]:
            if d not in used:
                faults.append(f"{folder}/CMakeLists.txt: {target_of[folder]} links {target_of[d]}, but no file of "
                              f"{folder}/ includes a header of {d}/")
    for fault in faults:
        print(fault)
    if faults:
        return 1
    print(f"layers: {len(FOLDERS)} folders, each including only what its library links, and linking only what it includes")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "."))
