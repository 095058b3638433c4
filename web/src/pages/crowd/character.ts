/**
 * The crowd page's character: the agents drawn as copies of a skinned character
 * (view/crowdBodies.ts) when the model folder has one (ModelFiles.character) or one is dropped
 * or picked alone; the "Bodies" box (on whenever there is a character, disabled without one)
 * switches the stage to sticks and back. The line under the model's names the character and,
 * once, the joints it has no bone for; a file that is not a usable character is refused in the
 * error panel, naming it.
 */
import type { Manifest } from '../../core/index';
import type { ModelFiles } from '../../runtime/models';
import { isCharacterFile } from '../../view/character';
import { CrowdBodies, loadCrowdBodies } from '../../view/crowdBodies';
import type { CrowdRenderer } from '../../view/crowdRenderer';
import { $, clearError, showError } from '../../view/ui';
import type { CrowdState } from './agents';

export interface CharacterHost {
  renderer: () => CrowdRenderer | null;
  manifest: () => Manifest | null;
  state: () => CrowdState;
  fail: (headline: string, e: unknown) => void;
  /** Ask for a draw (the stage changed while paused). */
  invalidate: () => void;
}

export class CrowdCharacter {
  constructor(private host: CharacterHost) {}

  /** Start loading the model's own character for `m`'s skeleton, `capacity` agents: its CrowdBodies, or why it failed; null when the model has none. */
  load(character: ModelFiles['character'], m: Manifest, capacity: number): Promise<unknown> | null {
    return character ? loadCrowdBodies(character, m.skeleton, m.features.up_axis, capacity).catch((e: unknown) => e) : null;
  }

  /** Draw the agents as `loaded` (what load() gave): bodies with the box on, or sticks (a failure is said in the error panel). */
  use(loaded: unknown): void {
    const r = this.host.renderer(), bodies = loaded instanceof CrowdBodies ? loaded : null;
    if (!r) return;
    if (loaded && !bodies) this.host.fail('Could not use the model\'s character, so the agents are sticks', loaded);
    r.setBodies(bodies);
    const box = $<HTMLInputElement>('bodies');
    box.disabled = !bodies;
    box.checked = r.showBodies = !!bodies;
    this.host.state().character = bodies?.name ?? null;
    const missing = bodies?.binding.missing ?? [];
    $('character-info').textContent = !bodies ? '' : `Bodies: ${bodies.name}` +
      (missing.length ? `, which has no bone for ${missing.length} joint${missing.length > 1 ? 's' : ''} (${missing.join(', ')}).` : '.');
    this.host.invalidate();
  }

  /** A character dropped or picked alone: the agents are drawn as it (the model stays); a file that is not one is refused and the bodies stay. */
  async drop(files: File[]): Promise<void> {
    const m = this.host.manifest(), r = this.host.renderer(), file = files.find((f) => isCharacterFile(f.name));
    if (!file) return;
    if (!m || !r || this.host.state().status === 'loading') {
      showError(m ? 'Wait until the model being opened is ready' : 'Open a model before its character');
      return;
    }
    clearError();
    const loaded = await this.load({ bytes: await file.arrayBuffer(), name: file.name }, m, r.capacity);
    if (this.host.manifest() !== m || this.host.renderer() !== r) return; // another model opened meanwhile
    if (loaded instanceof CrowdBodies) this.use(loaded);
    else this.host.fail(`Could not use ${file.name} as the agents' character`, loaded);
  }
}
