#!/usr/bin/env python3
# Tests scripts/imitation_errors.py on recordings written here: one segment where the policy
# repeats the expert's label one step late, and one frame where they turn to opposite sides; then
# a policy too timid before a collision.
import os, sqlite3, subprocess, sys, tempfile

SCRIPT = sys.argv[1]

def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)

def recording(path, frames, labels):
    # the columns of forestpilot's frames and labels tables that the script reads
    db = sqlite3.connect(path)
    db.execute('CREATE TABLE frames (segment_id INTEGER, frame_index INTEGER, '
               'policy_command REAL, y_m REAL, collision_obstacle INTEGER)')
    db.execute('CREATE TABLE labels (segment_id INTEGER, frame_index INTEGER, source TEXT, '
               'value REAL)')
    db.executemany('INSERT INTO frames VALUES (?, ?, ?, ?, ?)', frames)
    db.executemany('INSERT INTO labels VALUES (?, ?, ?, ?)', labels)
    db.commit()
    db.close()

with tempfile.TemporaryDirectory() as tmp:
    path = os.path.join(tmp, 'validation.db')
    late = [0, 0.5, 1, 0.5, 0, -0.5, -1, -0.5]
    recording(path,
              [(1, i, late[max(0, i - 1)], 0, None) for i in range(8)] + [(2, 0, 0.8, 0, None)],
              [(1, i, 'expert', v) for i, v in enumerate(late)] +
              [(2, 0, 'expert', -0.6), (2, 0, 'human', 0.7)])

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
    assert lines[5] == 'no collision', lines
    human = run(path, '--source', 'human')
    assert human.stdout.splitlines()[0] == '1 frames in 1 segments', human.stdout
    # the expert steers hard for 3 s, the policy barely, and it hits on the respawn's frame
    timid = os.path.join(tmp, 'timid.db')
    recording(timid, [(1, i, 0.1, None, None) for i in range(30)] + [(2, 30, 0.0, None, 7)],
              [(1, i, 'expert', 0.8) for i in range(30)] + [(2, 30, 'expert', 0.0)])
    lines = run(timid).stdout.splitlines()
    assert lines[4] == 'no ground truth: the lateral offset is unknown', lines
    assert lines[5] == ('1 collisions; over the 20 steps before each, the mean command was 0.80 '
                        'from straight for the expert, 0.10 for the policy: the expert past 0.3 '
                        'and the policy on the other side past 0.2 0, within 0.2 of straight 1, '
                        'on its side but 0.15 weaker 0, as strong 0; the expert within 0.3 0'), lines
    missing = run(os.path.join(tmp, 'missing.db'))
    assert missing.returncode != 0 and 'missing.db' in missing.stderr, missing.stderr
print('imitation_errors.py: all checks passed')
