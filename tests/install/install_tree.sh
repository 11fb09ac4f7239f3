#!/usr/bin/env bash
# An installed tree and the .deb on their own: `cmake --install` into a temporary prefix, `cpack -G DEB` and the
# .deb extracted into another (dpkg-deb -x), its Depends checked against the packages of the libraries its files
# link (dpkg -S). Then, with the build tree moved out of the way and from an unrelated folder, in each tree:
# `aacher plugins`, a 1-epoch quickstart from the installed configs, `aacher check-plugin` on an installed plugin
# (with a relative `urdf`, found in the installed data), the emulator, one MPI worker (`--mpi`), `import aacher`
# with only that tree on PYTHONPATH, and plugins/pointmass built out of tree against the installed SDK
# (find_package(AacherSDK)) and loaded.
# usage: install_tree.sh BUILD_DIR SOURCE_DIR WITH_PYTHON(0|1) LIMIT_S
# ctest runs it alone (RUN_SERIAL): no other test may find the build tree gone. It puts the tree back on every exit
# it sees, and its steps stop at LIMIT_S seconds, so a hang ends it before ctest's TIMEOUT would kill it unseen.
set -euo pipefail
build=$(cd "$1" && pwd -P) src=$(cd "$2" && pwd -P) with_python=$3 limit=$4
hidden="$build.moved-by-install-test"
if [ -e "$hidden" ]; then
  echo "$hidden exists (an earlier run was killed?): move it back to $build or remove it"
  exit 1
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/aacher-install.XXXXXX")
restore() {
  if [ -d "$hidden" ] && [ ! -e "$build" ]; then mv "$hidden" "$build"; fi
  rm -rf "$work"
}
trap restore EXIT
trap 'exit 130' INT TERM HUP

# step NAME COMMAND...: runs it (until LIMIT_S) with its output in $work/NAME.log, shown when it fails; its seconds
# go into $times.
times=""
step() {
  local name=$1 t0=$SECONDS
  shift
  [ $SECONDS -lt "$limit" ] || fail "$limit s are over before $name"
  if ! timeout $((limit - SECONDS)) "$@" >"$work/$name.log" 2>&1; then
    echo "FAIL: $name: $*"
    cat "$work/$name.log"
    exit 1
  fi
  times+=" $name $((SECONDS - t0))"
}
fail() { echo "FAIL: $*"; exit 1; }

step install cmake --install "$build" --prefix "$work/prefix"
step cpack cpack --config "$build/CPackConfig.cmake" -G DEB -B "$work/deb"
deb=$(ls "$work"/deb/*.deb)
step extract dpkg-deb -x "$deb" "$work/deb-root"

# Depends: the package of every library an installed ELF file links directly (its NEEDED entries, where ldd finds
# them), by dpkg -S (with or without merged /usr), or a name that package provides. The libraries those libraries
# link are their own packages' dependencies.
/usr/bin/python3 - "$deb" "$work/deb-root" <<'EOF' || fail "the Depends of $deb"
import os, re, subprocess, sys
deb, root = sys.argv[1:]
run = lambda *a: subprocess.run(a, capture_output=True, text=True)
depends = run("dpkg-deb", "-f", deb, "Depends").stdout.strip()
names = {alt.split()[0] for item in depends.split(",") for alt in item.split("|")}
needs = {}  # library path -> the installed files that link it
elf = [os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs
       if open(os.path.join(d, f), "rb").read(4) == b"\x7fELF"]
assert len(elf) > 5, f"only {len(elf)} ELF files in {deb}"
for f in elf:
    ldd = run("ldd", f).stdout
    assert "not found" not in ldd, f"{f} links libraries this machine lacks:\n{ldd}"
    where = {}
    for line in ldd.splitlines():
        w = line.split()
        if len(w) >= 3 and w[1] == "=>" and w[2].startswith("/"):
            where[w[0]] = w[2]
        elif w and w[0].startswith("/"):
            where[os.path.basename(w[0])] = w[0]
    for n in re.findall(r"\(NEEDED\).*\[(.*)\]", run("readelf", "-d", f).stdout):
        assert n in where, f"{f}: ldd does not say where {n} is:\n{ldd}"
        needs.setdefault(where[n], []).append(f)


def variants(lib):
    for p in (lib, os.path.realpath(lib)):
        yield p
        yield p[4:] if p.startswith("/usr/") else "/usr" + p


owner = {}
for line in run("dpkg", "-S", *{v for lib in needs for v in variants(lib)}).stdout.splitlines():
    pkg, path = line.split(": ", 1)
    owner[path] = pkg.split(",")[0].split(":")[0]
for lib, files in sorted(needs.items()):
    pkg = next((owner[v] for v in variants(lib) if v in owner), None)
    assert pkg, f"{files[0]} links {lib}, which no Debian package owns"
    provides = run("dpkg-query", "-W", "-f=${Provides}", pkg).stdout
    if not ({pkg} | {p.split()[0] for p in provides.split(",") if p.strip()}) & names:
        sys.exit(f"{files[0]} links {lib} of package {pkg}, missing from Depends: {depends}")
print(f"{os.path.basename(deb)}: {len(elf)} ELF files link {len(needs)} libraries, each one's package in Depends: "
      f"{depends}")
EOF

cp -r "$src/plugins/pointmass" "$work/pointmass"  # the third party's own project
mkdir "$work/project"
mv "$build" "$hidden" || fail "cannot move the build tree out of the way"

# check_tree TAG ROOT: the checks above on the tree installed at ROOT, from $work/project.
check_tree() {
  local tag=$1 root=$2
  local aacher="$root/bin/aacher"
  cd "$work/project"
  step "$tag-plugins" "$aacher" plugins --json
  /usr/bin/python3 - "$work/$tag-plugins.log" "$root" "$src" "$build" <<'EOF' || fail "aacher plugins --json in $root"
import json, sys
listing, root, src, build = sys.argv[1:]
text = open(listing).read()
for tree in (src, build):
    assert tree not in text, f"the listing names {tree}"
j = json.loads(text)
assert j["search_path"] == [f"{root}/lib/aacher/plugins"], j["search_path"]
names = {l["path"].rsplit("/", 1)[1] for l in j["libraries"] if l.get("loaded", True)}
need = {"aacher.so", "ddpg_her.so", "bullet_fetch.so", "simbody_aubo.so", "aubo_bridge.so", "pointmass.so"}
assert need <= names, f"missing {need - names}"
for l in j["libraries"]:
    assert l["path"].startswith(root + "/"), l["path"]
    for d in l.get("descriptors", []):
        for p in d["params"]:
            if p["key"] == "urdf":  # the descriptions installed beside the plugin
                assert p["default"].startswith(f"{root}/share/aacher/robots/"), (d["id"], p["default"])
EOF
  step "$tag-train" "$aacher" train "$root/share/aacher/configs/quickstart.yaml" --set train.epochs=1
  [ "$(wc -l < runs/quickstart/progress.csv)" -eq 2 ] || fail "$root: no epoch in runs/quickstart/progress.csv"
  grep -q "urdf: $root/share/aacher/robots/fetch/fetch.urdf" runs/quickstart/config.yaml ||
    fail "$root: the quickstart's resolved config does not take the installed fetch.urdf"
  rm -rf runs
  # A relative data path that is not in the working directory: the installed one.
  step "$tag-check-plugin" "$aacher" check-plugin "$root/lib/aacher/plugins/bullet_fetch.so" --id FetchReach \
    --set urdf=robots/fetch/fetch_roll100.urdf

  "$root/bin/aubo_emulator" --port 0 >"$work/$tag-emulator.log" 2>&1 &
  local pid=$! up=0
  for _ in $(seq 100); do
    grep -q '^listening on' "$work/$tag-emulator.log" && { up=1; break; }
    kill -0 $pid 2>/dev/null || break
    sleep 0.1
  done
  kill $pid 2>/dev/null || true
  wait $pid 2>/dev/null || true
  [ $up = 1 ] || { cat "$work/$tag-emulator.log"; fail "$root: aubo_emulator did not start"; }

  if [ -f "$root/lib/aacher/libaacher_mpi.so" ]; then  # one MPI worker (--mpi): the installed MPI library
    step "$tag-mpi" env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "$aacher" train \
      "$root/share/aacher/configs/pointmass.yaml" --set train.epochs=1 --mpi
    grep -qF "MPI: rank 0 of 1 (--mpi, $root/lib/aacher/libaacher_mpi.so)" "$work/$tag-mpi.log" ||
      fail "$root: --mpi did not load the installed libaacher_mpi.so: $(cat "$work/$tag-mpi.log")"
    rm -rf runs
  fi

  if [ "$with_python" = 1 ]; then
    step "$tag-python" env PYTHONPATH="$root/lib/python3/dist-packages" /usr/bin/python3 -c "
import aacher
assert aacher.__file__.startswith('$root/'), aacher.__file__
assert {d['path'].rsplit('/', 1)[0] for d in aacher.plugins()} == {'$root/lib/aacher/plugins'}
env = aacher.make('FetchReach')
assert env.settings['urdf'] == '$root/share/aacher/robots/fetch/fetch.urdf', env.settings['urdf']
obs, info = env.reset(seed=1)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
print('aacher', aacher.__version__, 'from', aacher.__file__, ': FetchReach steps, reward', reward)"
  fi

  rm -rf "$work/pm" "$work/dropin"
  step "$tag-pointmass-configure" cmake -S "$work/pointmass" -B "$work/pm" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$root" -DCMAKE_LIBRARY_OUTPUT_DIRECTORY="$work/dropin"
  grep -q "$root/lib/cmake/AacherSDK" "$work/pm/CMakeCache.txt" ||
    fail "$root: find_package(AacherSDK) found another SDK"
  step "$tag-pointmass-build" cmake --build "$work/pm"
  step "$tag-pointmass-check" "$aacher" check-plugin "$work/dropin/pointmass.so"
  step "$tag-pointmass-train" "$aacher" train "$root/share/aacher/configs/pointmass.yaml" \
    --set env.plugin="$work/dropin/pointmass.so" --set train.epochs=1
  grep -q "plugin: $work/dropin/pointmass.so" runs/pointmass/config.yaml ||
    fail "$root: pointmass.so was not the one loaded"
  rm -rf runs
  echo "$root: plugins, quickstart, check-plugin, emulator, MPI,$([ "$with_python" = 1 ] && echo " python,")" \
    "out-of-tree plugin: ok"
}

unset AACHER_PLUGIN_PATH PYTHONPATH AACHER_GYMNASIUM_FETCH AACHER_MPI_LIBRARY
check_tree prefix "$work/prefix"
check_tree deb "$work/deb-root/usr"
echo "install, .deb and both trees checked in ${SECONDS} s (seconds per step:$times)"
