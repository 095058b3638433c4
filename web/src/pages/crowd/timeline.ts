/**
 * The crowd's timeline and which agents are shown: the small pure rules behind the crowd page's
 * transport and its Hide / Solo / Show all buttons.
 */

/**
 * Length of the crowd's timeline, seconds: that of its longest agent, from its first frame to
 * its last ((frames - 1) frame times, so the transport's frame numbers are the longest agent's
 * frames). Every agent starts at time 0; a shorter agent repeats within the timeline (a loop
 * flows on into its next cycle, other motions start over at their placement), and at the end
 * the whole crowd starts over together (or stops, with the transport's Loop off). 0 when there
 * are no agents.
 */
export function crowdDuration(frames: Iterable<number>, frameTime: number): number {
  let longest = 0;
  for (const f of frames) longest = Math.max(longest, f);
  return longest > 1 ? (longest - 1) * frameTime : 0;
}

/** The agents hidden on the stage (the crowd itself and its zip keep them all). */
export class Visibility {
  private hidden = new Set<number>();

  isHidden(i: number): boolean {
    return this.hidden.has(i);
  }

  get size(): number {
    return this.hidden.size;
  }

  /** Hidden agents, in increasing order. */
  list(): number[] {
    return [...this.hidden].sort((a, b) => a - b);
  }

  /** Hide (or show) agent i; returns whether that changed anything. */
  set(i: number, hidden: boolean): boolean {
    if (this.hidden.has(i) === hidden) return false;
    if (hidden) this.hidden.add(i);
    else this.hidden.delete(i);
    return true;
  }

  /** Show agent i only, of agents 0..count-1; returns the agents whose visibility changed. */
  solo(i: number, count: number): number[] {
    const changed: number[] = [];
    for (let k = 0; k < count; k++) if (this.set(k, k !== i)) changed.push(k);
    return changed;
  }

  /** Show every agent; returns the agents that were hidden. */
  showAll(): number[] {
    const was = this.list();
    this.hidden.clear();
    return was;
  }
}
