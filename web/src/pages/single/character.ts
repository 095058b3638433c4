/**
 * The single view's character: the model's own (ModelFiles.character, a character.glb in its
 * folder) or one the user dropped (a GLB, glTF or FBX whose bones are named as the joints), shown
 * on every motion instead of (or with) the stick figures (view/characterStage.ts, retargeted by
 * view/retarget.ts). A dropped character stays across models while its bones match the new
 * model's joints; otherwise the new model's own character is shown, or none. The Character panel
 * names it, says once which joints it has no bone for, and picks what is drawn.
 */
import type { LocalPose, Skeleton } from '../../core/index';
import type { ModelFiles } from '../../runtime/models';
import { isCharacterFile, loadCharacter } from '../../view/character';
import { CharacterStage } from '../../view/characterStage';
import { CharacterError, bindCharacter, someNames, type CharacterBinding } from '../../view/retarget';
import { $, showError } from '../../view/ui';
import type { Viewer } from '../../view/viewer';

/** What is drawn: the character alone, the character over the sticks, the sticks alone. */
export type ShowMode = 'body' | 'both' | 'sticks';

/** What a test reads back (window.__herd.character()). */
export interface CharacterState {
  name: string;
  from: 'dropped' | 'model';
  /** Joints with a bone, of all joints; the joints without one; the bones that match no joint. */
  matched: number;
  joints: number;
  missing: string[];
  extra: string[];
  /** The fit of the character's armature to the skeleton (view/retarget.ts). */
  axes: string;
  scale: number;
  misfit: number;
  show: ShowMode;
  /** The info line as shown. */
  info: string;
  /** Per joint, the three.js world position of its bone on shown motion i at frame f (null: no bone). */
  bones(i: number, frame: number): (number[] | null)[];
  /** Per shown motion, whether its copy of the character was drawn at the last frame. */
  drawn(): boolean[];
}

export interface CharacterHost {
  viewer: Viewer;
  /** The open model's skeleton and up axis, or null before one is open. */
  skeleton(): { skeleton: Skeleton; up: 1 | 2 } | null;
  /** The shown motions' poses, in the viewer's order (the clip when shown, then the variations). */
  poses(): LocalPose[];
}

interface Loaded {
  root: Awaited<ReturnType<typeof loadCharacter>>;
  name: string;
}

const NONE = 'No character: drop a skinned GLB, glTF or FBX whose bones are named as the joints (mixamorig: and similar prefixes are fine).';

export class Character {
  private stage: CharacterStage;
  private dropped: Loaded | null = null;
  private from: CharacterState['from'] = 'model';
  private name = '';
  /** Said before the info line once: why the dropped character was let go. */
  private note = '';

  constructor(private host: CharacterHost) {
    this.stage = new CharacterStage(host.viewer);
    host.viewer.beforeDraw = (t) => this.stage.pose(host.poses(), t);
    $<HTMLSelectElement>('character-show').addEventListener('change', () => this.applyShow());
    this.describe();
  }

  /** A model was opened: keep the dropped character when it fits, else use the model's own (if any). */
  async modelOpened(own: ModelFiles['character']): Promise<void> {
    const sk = this.host.skeleton();
    this.note = '';
    this.use(null, 'model', '');
    if (!sk) return;
    if (this.dropped) {
      try {
        this.use(bindCharacter(this.dropped.root, sk.skeleton, sk.up, this.dropped.name), 'dropped', this.dropped.name);
        return;
      } catch (e) {
        if (!(e instanceof CharacterError)) throw e;
        this.note = `${this.dropped.name} is not shown: ${e.message}. `;
        this.dropped = null;
      }
    }
    if (!own) return;
    try {
      const root = await loadCharacter(own.bytes, own.name);
      this.use(bindCharacter(root, sk.skeleton, sk.up, own.name), 'model', own.name);
    } catch (e) {
      if (!(e instanceof CharacterError)) throw e;
      showError(`The model's character is not used: ${e.message}`, e.problems);
    }
  }

  /** Files dropped or picked with no model among them: one character file (a .gltf's buffers and
   *  textures may come with it). Throws CharacterError naming the file; the shown character stays. */
  async drop(files: File[]): Promise<void> {
    const chars = files.filter((f) => isCharacterFile(f.name));
    if (chars.length !== 1) {
      throw new CharacterError(`expected one character file (.glb, .gltf or .fbx), got ${chars.length}`, [chars.map((f) => f.name).join(', ')]);
    }
    const file = chars[0];
    const sk = this.host.skeleton();
    if (!sk) throw new CharacterError(`${file.name}: open a model first`, ['a character is matched to the joints of the open model']);
    const resources = new Map(files.filter((f) => f !== file).map((f) => [f.name, f as Blob]));
    const root = await loadCharacter(await file.arrayBuffer(), file.name, resources);
    const binding = bindCharacter(root, sk.skeleton, sk.up, file.name);
    this.dropped = { root, name: file.name };
    this.note = '';
    this.use(binding, 'dropped', file.name);
  }

  /** The viewer laid the motions out again: one copy of the character per shown motion. */
  layout(): void {
    this.stage.layout();
  }

  state(): CharacterState | null {
    const b = this.stage.binding;
    if (!b) return null;
    const show = $<HTMLSelectElement>('character-show').value as ShowMode;
    return {
      name: this.name, from: this.from, matched: b.bones.filter((x) => x).length, joints: b.bones.length,
      missing: [...b.missing], extra: [...b.extra], axes: b.axes, scale: b.scale, misfit: b.misfit, show,
      info: $('character-info').textContent ?? '',
      bones: (i, frame) => this.stage.bonePositions(i, this.host.poses()[i], frame),
      drawn: () => this.stage.drawn(),
    };
  }

  private use(b: CharacterBinding | null, from: CharacterState['from'], name: string): void {
    this.from = from;
    this.name = name;
    this.stage.set(b);
    const select = $<HTMLSelectElement>('character-show');
    select.disabled = !b;
    if (b) select.value = 'body';
    this.applyShow();
    this.describe();
  }

  private applyShow(): void {
    const has = !!this.stage.binding, mode = $<HTMLSelectElement>('character-show').value as ShowMode;
    this.stage.show = has && mode !== 'sticks';
    this.host.viewer.setSticks(!has || mode !== 'body');
  }

  /** The info line: the character, how many joints it covers, which it lacks (said once, here). */
  private describe(): void {
    const b = this.stage.binding;
    if (!b) {
      $('character-info').textContent = this.note + NONE;
      return;
    }
    const J = b.bones.length, n = J - b.missing.length;
    let text = `${this.note}${this.name}${this.from === 'model' ? " (the model's character)" : ''}: ${n} of ${J} joints have a bone`;
    if (b.missing.length) text += `; no bone for ${someNames(b.missing, 6)}, which move no part of the body`;
    if (b.extra.length) text += `; ${b.extra.length} bone${b.extra.length > 1 ? 's' : ''} the skeleton lacks keep${b.extra.length > 1 ? '' : 's'} the bind pose`;
    text += '.';
    if (b.misfit > 0.05) {
      text += ` Its bind pose is not the skeleton's rest pose (its bones are ${(100 * b.misfit).toFixed(0)} % of its size off the joints), so it moves with the joints' turns but not onto them.`;
    }
    $('character-info').textContent = text;
  }
}
