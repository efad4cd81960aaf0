#!/usr/bin/env bash
# Size limits on src/ (issue 9): no file over 600 lines and no function over
# 120 lines, so a reader can hold a file's structure and a function's whole
# logic in view.  Usage: check_sizes.sh SRC_DIR [--list]
#   --list  print every function over the limit and every file's length, and
#           exit 0 (for finding what to split).
set -u
src=${1:?usage: check_sizes.sh SRC_DIR [--list]}
mode=${2:-check}
MAX_FILE_LINES=600
MAX_FUNCTION_LINES=120
# Allowed over the limits, each for a reason (paths relative to SRC_DIR):
allow=(
  # None: every file meets both limits.  A file added here needs its reason.
)
command -v python3 >/dev/null || { echo "check_sizes: python3 not found" >&2; exit 2; }
python3 - "$src" "$mode" "$MAX_FILE_LINES" "$MAX_FUNCTION_LINES" "${allow[@]}" <<'PY'
import os, re, sys

src, mode, max_file, max_fn = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
allowed = set(sys.argv[5:])

def code_only(text):
    """The text with comments, string and character literals blanked (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith('//', i):
            j = text.find('\n', i)
            j = n if j < 0 else j
            out.append(' ' * (j - i)); i = j
        elif text.startswith('/*', i):
            j = text.find('*/', i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == '_')):
            k = text.find('(', i)
            delim = ')' + text[i + 2:k] + '"'
            j = text.find(delim, k)
            j = n if j < 0 else j + len(delim)
            out.append('""' + re.sub(r'[^\n]', ' ', text[i + 2:j])); i = j
        elif c in '"\'':
            if c == "'" and i > 0 and text[i - 1].isalnum():  # digit separator 1'000
                out.append(c); i += 1; continue
            j = i + 1
            while j < n and text[j] != c and text[j] != '\n':
                j += 2 if text[j] == '\\' else 1
            out.append(c + ' ' * (j - i - 1) + c); i = j + 1
        else:
            out.append(c); i += 1
    return ''.join(out)

SCOPES = re.compile(r'\b(namespace|struct|class|union|enum)\b')
CONTROL = re.compile(r'^\s*(if|for|while|switch|catch|do|else|try)\b')

def functions(path):
    """(name, first line, line count) of every function defined at namespace or class scope."""
    text = open(path, encoding='utf-8', errors='replace').read()
    # Preprocessor lines (and their continuations) hold no braces of the code.
    text = re.sub(r'(?m)^[ \t]*#(?:[^\n]*\\\n)*[^\n]*', lambda m: re.sub(r'[^\n]', ' ', m.group(0)), text)
    code = code_only(text)
    stack, found, head_start = [], [], 0
    line = 1
    line_of = []
    for ch in code:
        line_of.append(line)
        if ch == '\n':
            line += 1
    for i, ch in enumerate(code):
        if ch in ';}':
            if ch == '}' and stack:
                kind, name, first = stack.pop()
                if kind == 'function':
                    found.append((name, first, line_of[i] - first + 1))
            head_start = i + 1
        elif ch == '{':
            head = code[head_start:i]
            inside_function = any(k in ('function', 'other') for k, _, _ in stack)
            kind, name = 'other', ''
            if not inside_function:
                if SCOPES.search(head) and '(' not in head.split('=')[0]:
                    kind = 'scope'
                elif '(' in head and not CONTROL.match(head) and not head.rstrip().endswith('='):
                    kind = 'function'
                    m = re.search(r'([~\w:]+(?:operator\S*)?)\s*\(', head)
                    name = m.group(1) if m else '?'
                elif head.strip().startswith('extern'):
                    kind = 'scope'
            stripped = head.lstrip()
            first = line_of[head_start + (len(head) - len(stripped))] if stripped else line_of[i]
            stack.append((kind, name, first))
            head_start = i + 1
        elif ch == ':' and i + 1 < len(code) and code[i + 1] != ':' and i > 0 and code[i - 1] != ':':
            # "public:" / "private:" labels end a declaration's head.
            tail = code[head_start:i].strip()
            if tail in ('public', 'private', 'protected'):
                head_start = i + 1
    return found

bad = []
for root, _, files in os.walk(src):
    for f in sorted(files):
        if not f.endswith(('.cpp', '.h', '.hpp', '.cc')):
            continue
        path = os.path.join(root, f)
        rel = os.path.relpath(path, src)
        lines = sum(1 for _ in open(path, encoding='utf-8', errors='replace'))
        if rel in allowed:
            continue
        if lines > max_file:
            bad.append(f'{rel}: {lines} lines (at most {max_file})')
        for name, first, count in functions(path):
            if count > max_fn:
                bad.append(f'{rel}:{first}: {name} is {count} lines (at most {max_fn})')
for b in bad:
    print('sizes:', b)
if mode == '--list':
    sys.exit(0)
if bad:
    print(f'sizes: {len(bad)} over the limits (split them, or add a file to the allow-list with the reason)')
    sys.exit(1)
print('sizes: ok')
PY
