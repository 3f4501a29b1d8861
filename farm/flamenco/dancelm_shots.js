// A Flamenco 3 custom job type for dancelm: "DanceLM shots".
//
// UNTESTED WITH FLAMENCO: Flamenco cannot be installed where dancelm is developed, so this
// file has never run inside a Flamenco Manager. What is tested (tests/python/tools/test_batch_cli.py,
// with node) is that it compiles a job into the tasks below against a stand-in for
// Flamenco's `author` API as the built-in job types use it.
//
// What it does: one Flamenco task per shot of a DanceLM shot list (docs/FORMAT.md, "Shot
// list"). Each task runs the same per-shot command as scripts/batch.py does locally,
//     python3 DANCELM/scripts/batch.py SHOTS --shot N --jobs 1 --output-root OUT --model M --blender {blender}
// which runs scripts/blender/generate.py for row N in headless Blender, writes every output under
// a temporary name and renames it when complete, and skips the shot when its outputs are
// already up to date (a requeued task redoes only what is missing). The task fails
// (non-zero exit code) when the shot fails; its log is in OUT/logs/<shot>.log.
//
// A job compiler cannot read files, so the job names the rows to run as a range ("1-12",
// "1-4,7"): `python3 scripts/batch.py SHOTS --check` checks the list and counts its rows.
//
// Install (Flamenco 3.x):
//  1. Put the dancelm checkout, the shot list, its scenes and models, and the output folder
//     on the storage every Worker sees (Flamenco's shared storage), at the same paths or
//     under Flamenco's two-way variables.
//  2. Copy this file into the `scripts` folder beside the flamenco-manager executable
//     (create it if there is none) and restart the Manager.
//  3. Make sure the Manager's `blender` variable names Blender on each Worker (it does for
//     the built-in render job types), that Python 3 is on the Workers' PATH, and that the
//     Workers run the task type "blender" (flamenco-worker.yaml `task_types`).
//  4. The DanceLM add-on must be installed and enabled in the Workers' Blender (or leave it
//     out: generate.py then uses the add-on in the dancelm checkout, with its build/).
//  5. In Blender's Flamenco add-on, press "Refresh from Manager": "DanceLM shots" is listed
//     as a job type. Submitting sends the open .blend too, which this job type does not use.

const JOB_TYPE = {
    label: "DanceLM shots",
    description: "Continue the dance of every shot of a DanceLM shot list, one task per shot",
    settings: [
        { key: "shot_list", type: "string", subtype: "file_path", required: true,
          description: "The shot list (.json or .csv), as the Workers see it" },
        { key: "shots", type: "string", required: true, default: "1",
          description: "Rows to run, by number: 1-12, or 1-4,7" },
        { key: "output_root", type: "string", subtype: "dir_path", required: true,
          description: "Folder the rows' output paths are relative to (logs go to its logs/)" },
        { key: "model", type: "string", subtype: "file_path", required: false, default: "",
          description: "Model file of the rows that name none (empty: the add-on's own)" },
        { key: "dancelm_dir", type: "string", subtype: "dir_path", required: true,
          description: "The dancelm checkout on the Workers" },
        { key: "python", type: "string", required: true, default: "python3",
          description: "Python that runs scripts/batch.py on the Workers" },
    ],
};

function compileJob(job) {
    const settings = job.settings;
    for (const shot of shotNumbers(settings.shots)) {
        const task = author.Task(`shot-${shot}`, "blender");
        task.addCommand(author.Command("exec", {
            exe: settings.python,
            args: [
                `${settings.dancelm_dir}/scripts/batch.py`, settings.shot_list,
                "--shot", String(shot), "--jobs", "1",
                "--output-root", settings.output_root,
                "--model", settings.model || "",
                "--blender", "{blender}",  // the Manager's variable: Blender on this Worker
            ],
        }));
        job.addTask(task);
    }
}

// "1-4,7" -> [1, 2, 3, 4, 7]: row numbers, each once, in the order given.
function shotNumbers(text) {
    const numbers = [];
    for (const part of String(text).split(",").map(p => p.trim()).filter(p => p.length > 0)) {
        const m = /^(\d+)(?:-(\d+))?$/.exec(part);
        if (!m) {
            throw `shots: '${part}' is not a row number or a range such as 1-12`;
        }
        const first = parseInt(m[1], 10), last = m[2] === undefined ? first : parseInt(m[2], 10);
        if (first < 1 || last < first) {
            throw `shots: '${part}' is not a range of row numbers from 1 up`;
        }
        for (let n = first; n <= last; n++) {
            if (!numbers.includes(n)) numbers.push(n);
        }
    }
    if (numbers.length === 0) {
        throw "shots: no rows given (e.g. 1-12)";
    }
    return numbers;
}
