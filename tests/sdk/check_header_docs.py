"""Every field and function pointer of the public C headers carries a threading class that plugin.h defines
and a doc: `check_header_docs.py INCLUDE_DIR` prints each member that lacks one and exits 1."""

import pathlib
import re
import sys

STRUCT = re.compile(r"^(typedef )?struct \w+ \{$")


def classes(plugin_h):
    """The threading classes plugin.h defines: the `[name]` words of its header comment's list."""
    head = plugin_h.split("*/", 1)[0]
    return set(re.findall(r"^ \*   (\[[a-z-]+\])", head, re.M))


def members(text):
    """(line number, declaration, the comment before it and on its line) for each member of each struct."""
    lines = text.split("\n")
    inside, comment, out, n = False, "", [], 0
    while n < len(lines):
        s = lines[n].strip()
        n += 1
        if STRUCT.match(s):
            inside, comment = True, ""
        elif not inside:
            pass
        elif s.startswith("}"):
            inside = False
        elif s.startswith("/*") or comment.count("/*") > comment.count("*/"):
            comment += " " + s
        elif not s:
            comment = ""
        else:
            start, decl = n, s.split("/*", 1)[0]
            trailing = s[len(decl):]
            while ";" not in decl:  # a declaration over several lines
                s = lines[n].strip()
                n += 1
                decl += " " + s.split("/*", 1)[0]
                trailing += s[len(s.split("/*", 1)[0]):]
            out.append((start, " ".join(decl.split()), comment + " " + trailing))
            comment = ""
    return out


def main():
    folder = pathlib.Path(sys.argv[1])
    defined = classes((folder / "plugin.h").read_text())
    assert defined, "plugin.h defines no threading classes"
    bad = 0
    for header in sorted(folder.glob("*.h")):
        for n, decl, doc in members(header.read_text()):
            m = re.match(r"\s*/\*\s*(\[[a-z-]+\])\s*(.*)", doc)
            words = re.sub(r"/\*|\*/|\*", " ", m.group(2)).split() if m else []
            if not m or m.group(1) not in defined or not words:
                print(f"{header.name}:{n}: {decl}: needs one of {sorted(defined)} and a one-line doc; "
                      f"has {doc.strip()!r}")
                bad += 1
    print(f"{bad} member(s) without a threading class or a doc")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
