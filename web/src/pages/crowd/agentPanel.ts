/**
 * The crowd page's selected agent: its panel at the top of the side panel (what it is, its own
 * viewer, which shows the agent as the stage does: its body while the stage draws bodies, through
 * view/characterStage.ts, else its sticks) and Hide / Solo / Show all on the stage (the rules:
 * ./timeline.ts, Visibility).
 */
import { sampleSeed } from '../../core/index';
import type { Manifest } from '../../core/index';
import { agentColor, type CrowdRenderer } from '../../view/crowdRenderer';
import type { Playback } from '../../view/playback';
import { CharacterStage } from '../../view/characterStage';
import { rigPositions, type Rig } from '../../view/rig';
import { $ } from '../../view/ui';
import { Viewer } from '../../view/viewer';
import { posed, type Agent, type CrowdState } from './agents';
import type { Visibility } from './timeline';

/** What the panel reads from the page, when asked. */
export interface PanelHost {
  visibility: Visibility;
  /** The page's state: its `selected` is the panel's. */
  state(): CrowdState;
  manifest(): Manifest | null;
  rig(): Rig | null;
  agents(): (Agent | null)[];
  renderer(): CrowdRenderer | null;
  playback(): Playback | null;
}

export class AgentPanel {
  private detail: Viewer | null = null;
  /** The agent's body in its viewer, and the motion it plays. */
  private body: CharacterStage | null = null;
  private pose: Agent['pose'] | null = null;
  /** Whether the agent's viewer draws the body (null: not decided yet for this viewer). */
  private showing: boolean | null = null;

  constructor(private host: PanelHost) {}

  select(i: number | null): void {
    const state = this.host.state(), rig = this.host.rig(), m = this.host.manifest();
    state.selected = i;
    this.host.renderer()?.select(i);
    const agent = i === null ? null : this.host.agents()[i];
    $('agent-section').hidden = !agent;
    this.host.playback()?.invalidate();
    if (!agent || !rig || !m) return;
    this.showHidden();
    const s = agent.spec, ft = m.frame_time;
    $('agent-title').textContent = `#${s.index}`;
    $('agent-info').textContent = `seed ${s.seed}, variant ${s.variant} (sample seed ${sampleSeed(s.seed, s.variant)}); ` +
      `${(s.frames * ft).toFixed(1)} s, ${s.steps} steps${s.loop ? ', seamless loop' : ''}` +
      `${s.closeness ? `, closeness ${Math.round(s.closeness * 100)}%` : ''}; heading ${(agent.placement.heading * 180 / Math.PI).toFixed(0)}°.`;
    if (!this.detail) {
      this.detail = new Viewer($('detail-view'));
      this.detail.setRig(rig);
      this.detail.controls.addEventListener('change', () => this.host.playback()?.invalidate());
      const body = this.body = new CharacterStage(this.detail);
      this.detail.beforeDraw = (t) => this.pose && body.pose([this.pose], t);
    }
    this.detail.setActors([{ label: `agent ${s.index}`, color: `#${agentColor(s.index).getHexString()}`, positions: rigPositions(rig, agent.pose), frames: agent.pose.frames }]);
    this.pose = agent.pose;
    this.body?.layout();
  }

  /** A new model: the agent's viewer goes (the next selection makes one for the new rig). */
  reset(): void {
    this.detail?.renderer.dispose();
    this.detail = this.body = this.pose = this.showing = null;
    $('detail-view').replaceChildren();
  }

  /** The agent's viewer at playback time `time`, while its panel is open: its body or its sticks, as the stage draws it. */
  render(time: number): void {
    if ($('agent-section').hidden || !this.detail || !this.body) return;
    const r = this.host.renderer(), character = r?.character ?? null, show = !!r?.showBodies;
    if (this.body.binding !== character) this.body.set(character);
    if (this.showing !== show) {
      this.showing = this.body.show = show;
      this.detail.setSticks(!show);
    }
    this.detail.render(time);
  }

  /** Hide or show the selected agent. */
  toggleHidden(): void {
    const i = this.host.state().selected, v = this.host.visibility;
    if (i !== null && v.set(i, !v.isHidden(i))) this.applyVisibility([i]);
  }

  solo(): void {
    const i = this.host.state().selected;
    if (i !== null) this.applyVisibility(this.host.visibility.solo(i, this.host.agents().length));
  }

  /** Put the agents whose visibility changed on (or off) the stage. */
  applyVisibility(changed: number[]): void {
    const agents = this.host.agents();
    for (const i of changed) {
      const g = agents[i];
      if (g) this.host.renderer()?.setAgent(i, this.host.visibility.isHidden(i) ? null : posed(g));
    }
    this.showHidden();
    this.host.playback()?.invalidate();
  }

  /** The Show all button and the selected agent's Hide / Show label. */
  showHidden(): void {
    const v = this.host.visibility, n = v.size, all = $<HTMLButtonElement>('show-all');
    all.hidden = n === 0;
    all.textContent = `Show all (${n} hidden)`;
    const i = this.host.state().selected, hidden = i !== null && v.isHidden(i);
    $('agent-hide').textContent = hidden ? 'Show' : 'Hide';
    $('agent-hidden').hidden = !hidden;
  }
}
