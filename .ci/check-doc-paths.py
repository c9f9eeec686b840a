#!/usr/bin/env python3
"""Every path written in backticks in the given Markdown files exists in the repository.

A backticked token counts as a path when its first component is a top-level entry of the
repository (`crates/dmp/src/lib.rs`, `deploy/`, `README.md`) or when it ends in a source or
document extension (`.rs`, `.md`, ...), in which case it must be written from the repository
root too. Zenoh key expressions (`dmplab/...`) and Rust paths (`dmp::Gp`) are not paths.
Exit status 1 lists the missing ones.
"""
import os
import re
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
top = set(os.listdir(root))
extensions = (".rs", ".md", ".toml", ".proto", ".sh", ".py", ".json5", ".json", ".yaml", ".service")
missing = []
for doc in sys.argv[1:]:
    text = open(os.path.join(root, doc), encoding="utf-8").read()
    # Fenced code blocks hold diagrams and commands, not path references.
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    for line_no, line in enumerate(text.splitlines(), 1):
        for token in re.findall(r"`([^`\s]+)`", line):
            token = token.rstrip(".,:;")
            first = token.split("/")[0]
            if first not in top and not token.endswith(extensions):
                continue
            if any(c in token for c in "<>*"):
                continue
            if not os.path.exists(os.path.join(root, token)):
                missing.append(f"{doc}: `{token}` does not exist")
for m in missing:
    print(m)
sys.exit(1 if missing else 0)
