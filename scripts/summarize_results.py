#!/usr/bin/env python3
"""Summarise the JUnit XML files colcon test wrote; exit 1 on any failure or no test at all.

Usage: summarize_results.py BUILD_DIR
"""
import pathlib
import sys
import xml.etree.ElementTree as ET


def main() -> int:
    """Print one closing line 'N passed, N failed, N skipped' over all packages."""
    build = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else 'build')
    totals = {'tests': 0, 'failures': 0, 'errors': 0, 'skipped': 0}
    for xml_file in sorted(build.glob('*/pytest.xml')):
        root = ET.parse(xml_file).getroot()
        suites = [root] if root.tag == 'testsuite' else list(root.iter('testsuite'))
        counts = {k: sum(int(s.get(k, 0)) for s in suites) for k in totals}
        for k in totals:
            totals[k] += counts[k]
        print(f'{xml_file.parent.name}: {counts["tests"]} tests, '
              f'{counts["failures"] + counts["errors"]} failed, {counts["skipped"]} skipped')
    failed = totals['failures'] + totals['errors']
    passed = totals['tests'] - failed - totals['skipped']
    print(f'{passed} passed, {failed} failed, {totals["skipped"]} skipped')
    return 1 if failed or totals['tests'] == 0 else 0


if __name__ == '__main__':
    sys.exit(main())
