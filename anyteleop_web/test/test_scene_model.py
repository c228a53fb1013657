"""SceneModel: what each browser must receive, coalesced, for any number of sessions."""
import threading

import numpy as np
import pytest

from anyteleop_web.scene_model import SceneModel, matrix_to_meshcat, normalise_path


def T(x=0.0, y=0.0, z=0.0):
    M = np.eye(4)
    M[:3, 3] = (x, y, z)
    return M


def test_matrix_is_column_major_like_meshcat():
    M = T(1, 2, 3)
    m = matrix_to_meshcat(M)
    assert m[12:15] == (1.0, 2.0, 3.0)            # translation last column -> entries 12..14
    assert np.allclose(np.asarray(m).reshape(4, 4).T, M)
    with pytest.raises(ValueError):
        matrix_to_meshcat(np.full((4, 4), np.nan))
    with pytest.raises(ValueError):
        matrix_to_meshcat(np.eye(3))


def test_paths_are_normalised_and_confined_to_the_root():
    assert normalise_path('meshcat//a/b/') == '/meshcat/a/b'
    s = SceneModel()
    with pytest.raises(ValueError):
        s.set_transform('/elsewhere/x', np.eye(4))
    with pytest.raises(ValueError):
        s.set_transform('', np.eye(4))


def test_late_joiner_gets_everything_and_reset():
    s = SceneModel()
    s.set_object('/meshcat/a', b'A')
    s.set_transform('/meshcat/a', T(1))
    s.set_property('/meshcat/a', 'visible', False)
    d = s.changes_since(0)
    assert d.reset and d.objects == [b'A'] and d.properties == [('/meshcat/a', 'visible', False)]
    assert [p for p, _ in d.transforms] == ['/meshcat/a'] and d.seq == s.seq


def test_incremental_changes_are_exactly_what_changed_and_coalesced():
    s = SceneModel()
    s.set_object('/meshcat/a', b'A')
    s.set_transform('/meshcat/a', T(1))
    s.set_transform('/meshcat/b', T(2))
    seen = s.changes_since(0).seq
    # many updates of one path between two reads of a slow browser -> one entry, the latest
    for k in range(100):
        s.set_transform('/meshcat/a', T(1, k))
    d = s.changes_since(seen)
    assert not d.reset and d.objects == [] and len(d.transforms) == 1
    assert d.transforms[0][1][13] == 99.0
    assert s.changes_since(d.seq).empty


def test_unchanged_values_do_not_create_changes():
    s = SceneModel()
    assert s.set_transform('/meshcat/a', T(1))
    seq = s.seq
    assert not s.set_transform('/meshcat/a', T(1) + 1e-9)      # below the stored precision
    assert s.set_object('/meshcat/o', b'X') and not s.set_object('/meshcat/o', b'X')
    assert s.set_property('/meshcat/a', 'visible', True) and not s.set_property('/meshcat/a', 'visible', True)
    assert s.changes_since(seq).transforms == []
    assert s.set_transforms([('/meshcat/a', T(1)), ('/meshcat/c', T(3))]) == 1


def test_delete_subtree_and_tombstones():
    s = SceneModel()
    s.set_object('/meshcat/r/a', b'A')
    s.set_transform('/meshcat/r/a', T(1))
    s.set_object('/meshcat/rx', b'B')            # same prefix, different subtree: kept
    seen = s.seq
    assert s.delete('/meshcat/r')
    assert not s.delete('/meshcat/r')            # nothing left there
    d = s.changes_since(seen)
    assert d.deletes == ['/meshcat/r'] and d.objects == [] and d.transforms == []
    assert s.paths()['objects'] == ['/meshcat/rx']
    # re-created after the delete: the delete comes first, then the new object
    s.set_object('/meshcat/r/a', b'A2')
    d = s.changes_since(seen)
    assert d.deletes == ['/meshcat/r'] and d.objects == [b'A2']
    # a new browser never gets deletes
    assert s.changes_since(0).deletes == []


def test_forgotten_tombstones_force_a_full_resend():
    s = SceneModel(max_tombstones=3)
    s.set_object('/meshcat/keep', b'K')
    seen = s.seq
    for i in range(5):
        s.set_object(f'/meshcat/t{i}', b'x')
        s.delete(f'/meshcat/t{i}')
    d = s.changes_since(seen)
    assert d.reset and d.objects == [b'K']
    assert not s.changes_since(s.seq).reset


def test_objects_come_in_creation_order():
    s = SceneModel()
    for i in range(20):
        s.set_object(f'/meshcat/o{i}', bytes([i]))
    assert s.changes_since(0).objects == [bytes([i]) for i in range(20)]


def test_concurrent_writers_and_readers_converge():
    s = SceneModel()
    stop = threading.Event()
    state: dict[str, tuple] = {}
    seq = [0]

    def reader():
        while not stop.is_set():
            d = s.changes_since(seq[0])
            if d.reset:
                state.clear()
            for p, m in d.transforms:
                state[p] = m
            seq[0] = d.seq

    def writer(k):
        for i in range(2000):
            s.set_transform(f'/meshcat/w{k}', T(i))

    rt = threading.Thread(target=reader)
    rt.start()
    ws = [threading.Thread(target=writer, args=(k,)) for k in range(3)]
    for w in ws:
        w.start()
    for w in ws:
        w.join()
    stop.set()
    rt.join()
    d = s.changes_since(seq[0])
    for p, m in d.transforms:
        state[p] = m
    assert {p: m[12] for p, m in state.items()} == {f'/meshcat/w{k}': 1999.0 for k in range(3)}
