#!/usr/bin/python3
"""Checks that what the documentation quotes from the repository still exists.

usage: check_references.py REPOSITORY_ROOT

It reads the pages at test time, so it stays right as the pages and the sources change:

1. Files. Every repository path quoted in README.md or docs/*.md, in `backticks` or as the
   target of a [link](target), must exist. A quoted token is taken for a path when it is one
   word of letters, digits and `_ . - /` and either ends in a file extension or starts with a
   top-level folder of the repository (`tests/`, `scripts/`, ...) or with a folder of
   include/amppi/ (`core/`, `bullet/`, ...: the pages abbreviate the headers so). It may be
   relative to the repository, to the page's folder, to include/ or to include/amppi/; a bare
   file name (`concepts.hpp`) must name some file of the repository. Outputs the runs make
   (`results/...`, `build/...`, and bare names of logs and figures) are not checked. Comments
   of the library's headers and the examples' sources that name a file under a top-level folder
   (`tests/bullet/door_test.cpp`) are checked the same way.

2. Configuration keys. Every key quoted in docs/tuning.md (a `dotted.lowercase_name` in
   backticks, alone or as `--set key=value`) must be read by some example: the keys read are
   the string literals of the calls get<T>("key", get_choice("key", get_vector3("key" and
   get_numbers("key" in examples/ and include/ (the library may read settings on the
   examples' behalf). COMPOSED_KEYS lists the keys a program builds at run time, which no
   literal shows.

3. Solver settings. docs/tuning.md says it lists every field of amppi::SolverConfig: each data
   member declared in include/amppi/core/config.hpp must open a row of its table (`field`).

4. Line numbers. No page quotes a line of a source file (`solver.hpp:97`, as in a compiler's
   message): they move with every edit. Write `LINE` or leave the number out.

Exit status 0 when everything is found; otherwise 1, with one line per miss (page:line).
"""
import os
import re
import sys

# Keys read under a name composed at run time, e.g. get<double>(prefix + ".Q_o", ...): no string
# literal holds them, so they are listed here, each with the source that builds it. Empty today.
COMPOSED_KEYS = {
}

FILE_EXTENSIONS = ("hpp", "cpp", "h", "py", "sh", "md", "txt", "cmake", "in", "dox", "json",
                   "csv", "png")
# Files the examples and scripts write: quoted by bare name (`door_timing.png`) they are outputs.
OUTPUT_EXTENSIONS = ("json", "csv", "png")
GENERATED_FOLDERS = ("results", "build")
# Folders that scripts/install_deps.sh fills (npm), not the repository.
GENERATED_PREFIXES = ("viewer/node_modules", "viewer/dist")
SOURCE_FOLDERS_WITH_COMMENTS = ("include", "examples")

PATH_TOKEN = re.compile(r"^[A-Za-z0-9_.\-/]+$")
INLINE_CODE = re.compile(r"(`+)(.+?)\1")
LINK = re.compile(r"\]\(([^)\s]+)\)")
KEY = re.compile(r"(?<![\w./:-])([a-z][a-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)+)(?![\w(./:])")
KEY_READ = re.compile(
    r"\b(?:get\s*<[^;(]*?>|get_choice|get_vector3|get_numbers)\s*\(\s*\"([^\"]+)\"")
SOURCE_LINE = re.compile(r"[\w/.-]+\.(?:hpp|cpp|h|py|sh|cmake):\d+")
PATH_IN_COMMENT = re.compile(r"(?<![\w/.<>{}$-])((?:%s)/[\w./-]*\.(?:%s))\b")


def repository_files(root):
    """Every file under root, relative, skipping git's folder and build outputs."""
    files = set()
    for folder, subfolders, names in os.walk(root):
        relative = os.path.relpath(folder, root)
        if relative == ".":
            subfolders[:] = [s for s in subfolders
                             if not s.startswith(".") and s not in GENERATED_FOLDERS]
        for name in names:
            files.add(os.path.normpath(os.path.join(relative, name)))
    return files


def strip_fenced_blocks(text):
    """The page with fenced code blocks blanked (their lines kept, for line numbers)."""
    out, fenced = [], False
    for line in text.split("\n"):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            out.append("")
        else:
            out.append("" if fenced else line)
    return out


def code_spans(lines):
    """(line number, text) of each inline code span."""
    for number, line in enumerate(lines, 1):
        for match in INLINE_CODE.finditer(line):
            yield number, match.group(2).strip()


class Checker:
    def __init__(self, root):
        self.root = root
        self.files = repository_files(root)
        self.folders = {os.path.dirname(f) for f in self.files}
        for f in list(self.folders):
            while f:
                f = os.path.dirname(f)
                self.folders.add(f)
        self.basenames = {os.path.basename(f) for f in self.files}
        self.top_level = {f.split(os.sep)[0] for f in self.files if os.sep in f}
        include = os.path.join("include", "amppi")
        self.header_folders = {f.split(os.sep)[2] for f in self.files
                               if f.startswith(include + os.sep) and f.count(os.sep) > 2}
        self.misses = []

    def exists(self, path):
        path = os.path.normpath(path)
        return path in self.files or path in self.folders

    def looks_like_path(self, token):
        if not PATH_TOKEN.match(token) or token.startswith(("-", ".", "/")):
            return False
        first = token.split("/")[0]
        extension = token.rsplit(".", 1)[-1] if "." in os.path.basename(token.rstrip("/")) else ""
        if "/" in token:
            return (first in self.top_level or first in self.header_folders or first == "amppi"
                    or first in GENERATED_FOLDERS or extension in FILE_EXTENSIONS)
        return extension in FILE_EXTENSIONS

    def path_found(self, token, page_folder):
        if token.split("/")[0] in GENERATED_FOLDERS or token.startswith(GENERATED_PREFIXES):
            return True
        if "/" not in token:
            extension = token.rsplit(".", 1)[-1]
            return extension in OUTPUT_EXTENSIONS or token in self.basenames
        bases = ("", page_folder, "include", os.path.join("include", "amppi"))
        return any(self.exists(os.path.join(base, token)) for base in bases)

    def miss(self, where, what):
        self.misses.append(f"{where}: {what}")

    def check_page(self, page):
        with open(os.path.join(self.root, page), encoding="utf-8") as f:
            text = f.read()
        for number, line in enumerate(text.split("\n"), 1):
            for quoted in SOURCE_LINE.findall(line):
                self.miss(f"{page}:{number}", f"{quoted} quotes a line number, which moves")
        lines = strip_fenced_blocks(text)
        folder = os.path.dirname(page)
        for number, span in code_spans(lines):
            if self.looks_like_path(span) and not self.path_found(span, folder):
                self.miss(f"{page}:{number}", f"`{span}` names no file of the repository")
        for number, line in enumerate(lines, 1):
            for target in LINK.findall(line):
                target = target.split("#")[0]
                if not target or re.match(r"^[a-z]+:", target):
                    continue  # an anchor on the page, or a URL
                if not self.exists(os.path.join(folder, target)):
                    self.miss(f"{page}:{number}", f"link to {target}, which does not exist")

    def check_source_comments(self):
        folders = "|".join(re.escape(f) for f in sorted(self.top_level))
        pattern = re.compile(PATH_IN_COMMENT.pattern % (folders, "|".join(FILE_EXTENSIONS)))
        for source in sorted(self.files):
            if not source.startswith(SOURCE_FOLDERS_WITH_COMMENTS) or \
                    not source.endswith((".hpp", ".cpp")):
                continue
            with open(os.path.join(self.root, source), encoding="utf-8") as f:
                for number, line in enumerate(f, 1):
                    comment = line.split("//", 1)
                    if len(comment) < 2:
                        continue
                    for path in pattern.findall(comment[1]):
                        if not self.exists(path):
                            self.miss(f"{source}:{number}", f"{path} does not exist")

    def keys_read(self):
        keys = set(COMPOSED_KEYS)
        for source in self.files:
            if source.startswith(("examples", "include")) and \
                    source.endswith((".hpp", ".cpp")):
                with open(os.path.join(self.root, source), encoding="utf-8") as f:
                    keys.update(KEY_READ.findall(f.read()))
        return keys

    def check_keys(self, page):
        keys = self.keys_read()
        if not keys:
            self.miss(page, "no example reads any key: the pattern of the getters changed?")
            return
        with open(os.path.join(self.root, page), encoding="utf-8") as f:
            lines = strip_fenced_blocks(f.read())
        for number, span in code_spans(lines):
            for key in KEY.findall(span):
                if key.rsplit(".", 1)[-1] in FILE_EXTENSIONS:
                    continue  # a file name
                if key not in keys:
                    self.miss(f"{page}:{number}", f"`{key}` is a key no example reads")

    def check_solver_fields(self, page):
        header = os.path.join("include", "amppi", "core", "config.hpp")
        with open(os.path.join(self.root, header), encoding="utf-8") as f:
            text = f.read()
        body = re.search(r"struct SolverConfig \{(.*?)\n *(?:void validate|private:)", text, re.S)
        fields = re.findall(r"^ *[\w:<>]+ +(\w+)(?: *=[^;]*)?;", body.group(1) if body else "",
                            re.M)
        if not fields:
            self.miss(header, "no SolverConfig fields found: the declaration changed?")
        with open(os.path.join(self.root, page), encoding="utf-8") as f:
            rows = "\n".join(line for line in f if line.startswith("| `"))
        for field in fields:
            if not re.search(r"^\| [^|]*`%s`" % field, rows, re.M):
                self.miss(page, f"SolverConfig::{field} has no row in the table of every setting")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    checker = Checker(os.path.abspath(sys.argv[1]))
    pages = ["README.md"] + sorted(os.path.join("docs", p)
                                   for p in os.listdir(os.path.join(checker.root, "docs"))
                                   if p.endswith(".md"))
    for page in pages:
        checker.check_page(page)
    checker.check_source_comments()
    checker.check_keys(os.path.join("docs", "tuning.md"))
    checker.check_solver_fields(os.path.join("docs", "tuning.md"))
    for line in checker.misses:
        print(line)
    print(f"check_references.py: {len(pages)} pages, {len(checker.misses)} stale references")
    return 1 if checker.misses else 0


if __name__ == "__main__":
    sys.exit(main())
