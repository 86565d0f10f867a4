# CI: install as the README says, run its test command, and publish the comparison of the
# analytic and the optimal trajectory of every shipped scenario (report/report.md and its
# pictures, written by tests/runs/test_ci_comparison.py even when a test fails).
name: ci

on:
  push:
  pull_request:

jobs:
  test:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install and test (the README's test command)
        run: python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" && .venv/bin/python -m pytest
      - name: Lint
        if: always()
        run: .venv/bin/ruff check . && .venv/bin/ruff format --check .
      - name: Publish the analytic-vs-optimal comparison as the job summary
        if: always()
        run: |
          if [ -f report/report.md ]; then
            sed 's#](runs/#](report/runs/#g' report/report.md >> "$GITHUB_STEP_SUMMARY"
          else
            echo "No report/report.md was written." >> "$GITHUB_STEP_SUMMARY"
          fi
      - name: Upload the report and its pictures
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: analytic-vs-optimal-report
          path: |
            report/report.md
            report/runs/*/plots/*.png
            report/runs/*/summary.json
          if-no-files-found: warn
