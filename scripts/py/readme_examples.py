"""The README's curl examples (the block between `<!-- curl-examples:begin -->` and
`<!-- curl-examples:end -->`, each command followed by `# -> <status>`), against a live server.

    /usr/bin/python3 scripts/py/readme_examples.py README.md http://127.0.0.1:9000

runs every example with bash against that server and exits 1 if any answers another status.
The service tests import `examples()` and `run()` and check every answer against openapi.yaml."""
import re
import subprocess
import sys

README_URL = "http://127.0.0.1:8080"


def examples(readme_path):
    """[(command, expected status)] of the README's curl block, in order."""
    with open(readme_path, encoding="utf-8") as f:
        text = f.read()
    block = text.split("<!-- curl-examples:begin -->")[1].split("<!-- curl-examples:end -->")[0]
    return [(cmd.strip(), int(status))
            for cmd, status in re.findall(r"(curl .*?)#\s*->\s*(\d{3})", block, flags=re.S)]


def run(command, base_url, timeout=60):
    """Runs one example against `base_url`: (returncode, status, content type, body, stderr)."""
    command = command.replace(README_URL, base_url.rstrip("/"))
    p = subprocess.run(["bash", "-c", command + " -w '\\n%{http_code} %{content_type}'"],
                       capture_output=True, timeout=timeout)
    body, _, tail = p.stdout.rpartition(b"\n")
    status, _, ctype = tail.decode().partition(" ")
    return p.returncode, int(status or 0), ctype, body, p.stderr


def main(readme_path, base_url):
    failures = 0
    for command, expected in examples(readme_path):
        rc, status, _, body, err = run(command, base_url)
        ok = rc == 0 and status == expected
        failures += not ok
        print(f"{'ok  ' if ok else 'FAIL'} {status} (expected {expected}) {command.splitlines()[0][:90]}")
        if not ok:
            print("     " + (body or err).decode("utf-8", "replace")[:300])
    print(f"readme examples: {failures} of {len(examples(readme_path))} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
