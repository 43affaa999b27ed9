#!/usr/bin/env python3
# Tests scripts/imitation_errors.py on a recording written here: one segment where the policy
# repeats the expert's label one step late, and one frame where they turn to opposite sides.
import os, sqlite3, subprocess, sys, tempfile

SCRIPT = sys.argv[1]

def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)

with tempfile.TemporaryDirectory() as tmp:
    path = os.path.join(tmp, 'validation.db')
    db = sqlite3.connect(path)
    db.execute('CREATE TABLE frames (segment_id INTEGER, frame_index INTEGER, '
               'policy_command REAL, y_m REAL)')
    db.execute('CREATE TABLE labels (segment_id INTEGER, frame_index INTEGER, source TEXT, '
               'value REAL)')
    labels = [0, 0.5, 1, 0.5, 0, -0.5, -1, -0.5]
    for i, label in enumerate(labels):
        db.execute('INSERT INTO frames VALUES (1, ?, ?, 0)', (i, labels[max(0, i - 1)]))
        db.execute("INSERT INTO labels VALUES (1, ?, 'expert', ?)", (i, label))
    db.execute('INSERT INTO frames VALUES (2, 0, 0.8, 0)')
    db.execute("INSERT INTO labels VALUES (2, 0, 'expert', -0.6)")
    db.execute("INSERT INTO labels VALUES (2, 0, 'human', 0.7)")
    db.commit()
    db.close()

    out = run(path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == '9 frames in 2 segments', lines
    # squared errors: seven of 0.25 and 1.96 over 9 frames
    assert lines[1].startswith('squared error 0.4122 against'), lines
    assert lines[2] == ('both past 0.25 on opposite sides: 11.1% of frames, 52.8% of the '
                        'squared error'), lines
    assert 'k=+1 0.0000' in lines[3] and 'k=+0 0.4122' in lines[3], lines  # one step late
    assert lines[4].endswith('(100.0% of the error)'), lines  # no offset: nothing to correct
    human = run(path, '--source', 'human')
    assert human.stdout.splitlines()[0] == '1 frames in 1 segments', human.stdout
    missing = run(os.path.join(tmp, 'missing.db'))
    assert missing.returncode != 0 and 'missing.db' in missing.stderr, missing.stderr
print('imitation_errors.py: all checks passed')
