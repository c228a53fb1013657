"""docs/interfaces.md stays true: every message it names is built, every message built is
documented, and every field or constant it lists for a message exists."""
import re
from pathlib import Path

import anyteleop_msgs.msg as msgs

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / 'docs' / 'interfaces.md').read_text()


def test_named_messages_exist_and_built_messages_are_documented():
    named = set(re.findall(r'anyteleop_msgs/([A-Z]\w*)', DOC))
    assert named
    for name in named:
        assert hasattr(msgs, name), f'docs/interfaces.md names anyteleop_msgs/{name}, which is not built'
    built = {p.stem for p in (ROOT / 'anyteleop_msgs' / 'msg').glob('*.msg')}
    assert built - named == set(), f'messages not documented in docs/interfaces.md: {built - named}'


def test_listed_fields_and_constants_exist():
    blocks = re.findall(r'`(\w+)` fields: (.*?)(?:\n\n|$)', DOC, flags=re.S)
    assert {b[0] for b in blocks} >= {'HandDetection', 'OperatorHand'}
    for name, text in blocks:
        cls = getattr(msgs, name)
        fields = set(cls.get_fields_and_field_types())
        for token in re.findall(r'`(\w+)`', text):
            assert token in fields or hasattr(cls, token), f'{name}.{token} is documented but not in the message'
        undocumented = fields - set(re.findall(r'`(\w+)`', text))
        assert not undocumented, f'{name} fields missing from docs/interfaces.md: {undocumented}'
