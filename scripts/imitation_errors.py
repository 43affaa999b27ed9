#!/usr/bin/env python3
# Where a learned policy's commands part from the expert's on the flights it flew itself: a
# recording with the policy's commands and the expert's labels of the same frames (a DAgger run's
# validation.db or iteration-N.db, or `forestpilot fly --policy P --out F.db`, which flies
# without the expert's takeover and labels every frame).
#     scripts/imitation_errors.py runs/compare/cnn-larger-1/validation.db
# It prints the squared error against the labels' variance; the share of frames, and of the
# error, where both commands pass 0.25 on opposite sides; the error with the policy's command
# compared with the label `k` steps earlier (k > 0: the policy lags the expert, k < 0: it leads);
# when the recording has the ground truth, how much of the error a linear term in the lateral
# offset from the segment's start (which the expert keeps small and the policy does not see)
# would remove; and what the two commanded in the two seconds before each collision.
import math, sqlite3, sys

STRONG = 0.25  # a command this far from straight is a decision to one side
SHIFTS = range(-3, 4)
BEFORE = 20  # control steps before a collision that show what led to it (2 s at 10 Hz)

def read_segments(path, source):
    try:
        db = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
        rows = db.execute(
            'SELECT f.segment_id, f.policy_command, l.value, f.y_m, f.collision_obstacle '
            'FROM frames f JOIN labels l '
            'ON l.segment_id = f.segment_id AND l.frame_index = f.frame_index '
            'WHERE l.source = ? AND f.policy_command IS NOT NULL '
            'ORDER BY f.segment_id, f.frame_index', (source,)).fetchall()
    except sqlite3.Error as e:
        sys.exit(f'{path}: not a forestpilot recording ({e}); pass a recording a policy flew')
    segments, collisions = {}, []
    for segment, policy, label, y, obstacle in rows:
        if obstacle is not None:  # a collision: the steps before it, across the respawn
            earlier = [(p, l) for s in segments.values() for p, l, _ in s]
            collisions.append(earlier[-BEFORE:])
        segments.setdefault(segment, []).append((policy, label, y))
    return list(segments.values()), [c for c in collisions if c]

def before_collisions(collisions):  # the second before each collision, by what the policy did
    kinds = {'opposite': 0, 'too weak': 0, 'weaker': 0, 'as strong': 0, 'expert calm': 0}
    policy_size = expert_size = 0.0
    for steps in collisions:
        p = sum(u for u, _ in steps) / len(steps)
        e = sum(l for _, l in steps) / len(steps)
        policy_size += abs(p) / len(collisions)
        expert_size += abs(e) / len(collisions)
        if abs(e) <= 0.3:
            kinds['expert calm'] += 1
        elif p * e < 0 and abs(p) > 0.2:
            kinds['opposite'] += 1
        elif abs(p) <= 0.2:
            kinds['too weak'] += 1
        elif abs(p) < abs(e) - 0.15:
            kinds['weaker'] += 1
        else:
            kinds['as strong'] += 1
    return kinds, policy_size, expert_size

def shifted_error(segments, k):  # policy at t against the label at t - k
    sse = n = 0
    for s in segments:
        for t in range(max(0, k), min(len(s), len(s) + k)):
            sse += (s[t][0] - s[t - k][1]) ** 2
            n += 1
    return sse / n if n else math.nan

def offset_correction(segments):  # the error left by the best linear term in the offset
    pairs = [(y - s[0][2], label - policy) for s in segments if s[0][2] is not None
             for policy, label, y in s if y is not None]
    if len(pairs) < 2:
        return None
    n = len(pairs)
    me = sum(e for e, _ in pairs) / n
    mr = sum(r for _, r in pairs) / n
    see = sum((e - me) ** 2 for e, _ in pairs)
    slope = sum((e - me) * (r - mr) for e, r in pairs) / see if see > 0 else 0.0
    return sum((r - mr - slope * (e - me)) ** 2 for e, r in pairs) / n + mr * mr

def main():
    args = sys.argv[1:]
    source = 'expert'
    if len(args) == 3 and args[1] == '--source':
        source = args[2]
    elif len(args) != 1:
        sys.exit('usage: imitation_errors.py RECORDING.db [--source LABELS] (default: expert)')
    segments, collisions = read_segments(args[0], source)
    frames = [f for s in segments for f in s]
    if not frames:
        sys.exit(f'{args[0]}: no frame has both a policy command and a label of {source!r}; pass a '
                 'recording a policy flew with the expert labelling (a DAgger validation.db)')
    n = len(frames)
    mean = sum(l for _, l, _ in frames) / n
    variance = sum((l - mean) ** 2 for _, l, _ in frames) / n
    errors = [(p - l) ** 2 for p, l, _ in frames]
    error = sum(errors) / n
    opposite = [p * l < 0 and abs(p) > STRONG and abs(l) > STRONG for p, l, _ in frames]
    print(f'{n} frames in {len(segments)} segments')
    print(f'squared error {error:.4f} against the labels\' variance {variance:.4f} '
          f'(explains {100 * (1 - error / variance):.1f}%)' if variance > 0 else
          f'squared error {error:.4f}; the labels do not vary')
    share = sum(e for e, o in zip(errors, opposite) if o) / sum(errors) if error > 0 else 0.0
    print(f'both past {STRONG} on opposite sides: {100 * sum(opposite) / n:.1f}% of frames, '
          f'{100 * share:.1f}% of the squared error')
    print('the policy against the label k steps earlier: ' +
          ', '.join(f'k={k:+d} {shifted_error(segments, k):.4f}' for k in SHIFTS))
    left = offset_correction(segments)
    if left is None:
        print('no ground truth: the lateral offset is unknown')
    else:
        print(f'a linear term in the lateral offset from the segment\'s start leaves {left:.4f} '
              f'({100 * left / error:.1f}% of the error)' if error > 0 else
              'no error to correct')
    if not collisions:
        print('no collision')
        return
    kinds, policy_size, expert_size = before_collisions(collisions)
    print(f'{len(collisions)} collisions; over the {BEFORE} steps before each, the mean command '
          f'was {expert_size:.2f} from straight for the expert, {policy_size:.2f} for the policy: '
          f'the expert past 0.3 and the policy on the other side past 0.2 {kinds["opposite"]}, '
          f'within 0.2 of straight {kinds["too weak"]}, on its side but 0.15 weaker '
          f'{kinds["weaker"]}, as strong {kinds["as strong"]}; the expert within 0.3 '
          f'{kinds["expert calm"]}')

if __name__ == '__main__':
    main()
