#!/usr/bin/python3
"""The headers `cmake --install` puts under include/pomona: include/pomona/*.h (the public API) and
the project headers they reach through #include "..." (the closure), written to
cmake/installed_headers.cmake. Run it after changing what a public header includes; the install
test (tests/install/check.sh) compiles every installed header against the installed tree alone,
so a header missing from the list fails there.

    /usr/bin/python3 tools/installed-headers.py"""
import os
import re
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
public = sorted("include/pomona/" + f for f in os.listdir(os.path.join(root, "include/pomona")) if f.endswith(".h"))
seen, stack = set(), list(public)
while stack:
    h = stack.pop()
    if h in seen:
        continue
    seen.add(h)
    for inc in re.findall(r'^#include\s+"([^"]+)"', open(os.path.join(root, h)).read(), re.M):
        for cand in (inc, "include/" + inc):
            if os.path.exists(os.path.join(root, cand)):
                stack.append(cand)
                break
        else:
            sys.exit("%s includes %s, which is not in the source tree" % (h, inc))
internal = sorted(h for h in seen if not h.startswith("include/"))
with open(os.path.join(root, "cmake/installed_headers.cmake"), "w") as f:
    f.write("# Written by tools/installed-headers.py: the project headers the public ones (include/pomona)\n"
            "# reach, installed under include/pomona with their paths. Do not edit by hand.\n"
            "set(POMONA_INSTALLED_HEADERS\n")
    for h in internal:
        f.write("  %s\n" % h)
    f.write(")\n")
print("%d public, %d reached" % (len(public), len(internal)))
