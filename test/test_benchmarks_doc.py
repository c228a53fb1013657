"""docs/benchmarks.md is what test/bench/write_benchmarks_md.py writes from the JSON files it names, so the
document cannot drift from the measurements; and the generator reads the values it claims to."""
from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location('write_benchmarks_md', REPO / 'test/bench/write_benchmarks_md.py')
gen = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = gen            # dataclasses look their module up while the class is made
_spec.loader.exec_module(gen)


def test_document_equals_the_generated_table():
    assert gen.DOC.read_text() == gen.render(), \
        'docs/benchmarks.md differs from the JSON: .venv/bin/python test/bench/write_benchmarks_md.py write'


def test_every_committed_json_is_named_by_a_row_and_records_its_command_and_load():
    named = {r.file for r in gen.ROWS}
    committed = {p.name for p in gen.JSON_DIR.glob('*.json')}
    assert committed == named, f'JSON files without rows: {committed - named}; rows without files: {named - committed}'
    for name in committed:
        rec = json.loads((gen.JSON_DIR / name).read_text())['recorded']
        assert rec['command'].startswith(f'.venv/bin/python test/bench/{Path(name).stem}.py'), name
        assert f'--json docs/benchmarks/{name}' in rec['command'], name
        assert rec['loadavg_1min']['min'] <= rec['loadavg_1min']['max'], name


def test_a_changed_json_value_changes_the_row_and_its_verdict(tmp_path):
    for name in {r.file for r in gen.ROWS}:
        shutil.copy(gen.JSON_DIR / name, tmp_path / name)
    row = next(r for r in gen.ROWS if r.file == 'bench_motion.json' and r.keys == ('limit_violations',
                                                                                    'margin_violations'))
    data = json.loads((tmp_path / row.file).read_text())
    data['limit_violations'], data['margin_violations'] = 0, 0
    (tmp_path / row.file).write_text(json.dumps(data))
    before = [ln for ln in gen.render(tmp_path, (row,)).splitlines() if ln.startswith(f'| {row.what}')]
    assert len(before) == 1 and '| 0 / 0 | == 0 / == 0 | yes / yes |' in before[0]
    data['margin_violations'] = 7
    (tmp_path / row.file).write_text(json.dumps(data))
    after = [ln for ln in gen.render(tmp_path, (row,)).splitlines() if ln.startswith(f'| {row.what}')]
    assert '| 0 / 7 | == 0 / == 0 | yes / no |' in after[0]
    assert f"`{data['recorded']['command']}`" in after[0]


def test_a_missing_key_or_file_is_an_error_naming_it(tmp_path):
    row = gen.Row('x', 'bench_x.json', ('a/b',), '{}')
    with pytest.raises(SystemExit, match='bench_x.json: missing'):
        gen.render(tmp_path, (row,))
    (tmp_path / 'bench_x.json').write_text(json.dumps({'a': {'c': 1}, 'recorded': {}}))
    with pytest.raises(KeyError, match="'a/b': no 'b'"):
        gen.render(tmp_path, (row,))
