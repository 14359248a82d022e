#!/usr/bin/env python3
"""The deepest stack frames of a firmware image, from GCC's -fstack-usage files.

    tools/arm/stack_report.py IMAGE.elf [--top N]

The cross build compiles everything with -fstack-usage (toolchain/), so each object
has a .su file listing every function's frame in bytes and whether it is static
(fixed), dynamic or bounded. This reads IMAGE.map (written next to the image) to find
the objects actually linked into IMAGE, and prints the N largest frames among the
functions that survived --gc-sections. A frame is one function's own stack; the total
depth is a path through the call graph (virtual calls and function pointers make a
static bound incomplete), which is why the images also paint the stack and print the
measured high-water mark at the end of every command.
"""
import argparse
import pathlib
import re
import subprocess
import sys


def linked_objects(map_path, build_dir):
    """.su files of the objects the map says were linked."""
    text = map_path.read_text(errors="replace")
    sus = set()
    # Archive members: "dsp/libbodyschema_dsp.a(lag_covariance.cpp.obj)"
    for archive, member in re.findall(r"(\S+?\.a)\(([^)]+\.obj)\)", text):
        archive_path = pathlib.Path(archive)
        if not archive_path.is_absolute():
            archive_path = build_dir / archive_path
        stem = member[: -len(".obj")]
        for su in archive_path.parent.glob(f"CMakeFiles/**/{stem}.su"):
            sus.add(su)
    # Objects linked directly: "firmware/.../main.cpp.obj"
    for obj in re.findall(r"^\s*(\S+\.obj)\s*$|^ \.\S+\s+0x\S+\s+0x\S+\s+(\S+\.obj)$", text, re.M):
        for o in obj:
            if o:
                p = pathlib.Path(o)
                p = p if p.is_absolute() else build_dir / p
                su = p.with_suffix(".su")
                if su.exists():
                    sus.add(su)
    return sorted(sus)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("image", type=pathlib.Path)
    parser.add_argument("--top", type=int, default=12)
    parser.add_argument("--build-dir", type=pathlib.Path,
                        help="the CMake build directory (default: found from the image)")
    args = parser.parse_args()
    image = args.image.resolve()
    map_path = image.with_suffix(".map")
    if not map_path.exists():
        sys.exit(f"stack_report: {map_path} not found; the image targets write it (-Wl,-Map)")
    build_dir = args.build_dir
    if build_dir is None:
        build_dir = image.parent
        while not (build_dir / "CMakeCache.txt").exists() and build_dir != build_dir.parent:
            build_dir = build_dir.parent
    sus = linked_objects(map_path, build_dir.resolve())
    if not sus:
        sys.exit("stack_report: no .su files found: the toolchain file adds -fstack-usage only when a "
                 "build directory is first configured; reconfigure it with `cmake --preset arm-cortex-m4f --fresh`")

    nm = subprocess.run(["arm-none-eabi-nm", "-C", str(image)], capture_output=True, text=True,
                        check=True).stdout
    present = {line.split(" ", 2)[2] for line in nm.splitlines() if line.count(" ") >= 2}
    present_bare = {re.sub(r"\(.*", "", name) for name in present}

    frames = {}
    for su in sus:
        for line in su.read_text(errors="replace").splitlines():
            parts = line.rsplit("\t", 2)
            if len(parts) != 3:
                continue
            where_name, size, kind = parts
            m = re.match(r"(.*?):(\d+):(\d+):(.*)", where_name)
            if not m:
                continue
            where = f"{pathlib.Path(m.group(1)).name}:{m.group(2)}"
            name = m.group(4)
            # "int main()" -> "main"; "void ns::f(args)" -> "ns::f"
            bare = re.sub(r"\(.*", "", name)
            bare = bare.split(" ")[-1] if " " in bare else bare
            bare = re.sub(r"^\{anonymous\}::", "(anonymous namespace)::", bare)
            bare = bare.replace("{anonymous}", "(anonymous namespace)")
            if not any(p == bare or p.endswith("::" + bare.split("::")[-1]) and bare.split("::")[-1] in p
                       for p in present_bare if p.endswith(bare.split("::")[-1])):
                continue
            key = (name, where)
            frames[key] = max(frames.get(key, (0, kind))[0], int(size)), kind

    ranked = sorted(frames.items(), key=lambda kv: -kv[1][0])[: args.top]
    print(f"stack frames of {image.name} (-fstack-usage; {len(frames)} functions linked):")
    for (name, where), (size, kind) in ranked:
        short = name if len(name) <= 90 else name[:87] + "..."
        print(f"  {size:6d} B  {kind:8s} {short}  [{where}]")


if __name__ == "__main__":
    main()
