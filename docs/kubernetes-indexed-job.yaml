# A shiftsweep sweep as a Kubernetes Indexed Job: pod K of `completions` runs
# shard K/N of the sweep with `--shard auto` (K from JOB_COMPLETION_INDEX,
# which Kubernetes sets in an Indexed Job's pods; N from SHIFTSWEEP_SHARDS,
# which must equal `completions`). Every pod writes its part to a shared
# volume and resumes its partial file when the pod is rerun (backoffLimit),
# so a killed pod costs only its rerun. Merge the parts when the Job is
# complete (a second Job, or by hand):
#
#   shiftsweep merge /sweep/out/part-*.csv --out /sweep/out/results.csv
#   shiftsweep status /sweep/out/part-*.csv     # what is done, what is missing
#
# NOT TESTED: no Kubernetes cluster was at hand. `--shard auto` itself is
# tested (tests/it/slurm.rs: shard_auto_reads_the_job_arrays_environment);
# the image name, the volume and the resources below are placeholders to
# adapt.
apiVersion: batch/v1
kind: Job
metadata:
  name: shiftsweep-upshift-grid
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: sweep
          image: registry.example.org/shiftsweep:latest   # an image with the shiftsweep binary
          env:
            - name: SHIFTSWEEP_SHARDS
              value: "8"                                  # = completions
            - name: RAYON_NUM_THREADS
              value: "4"                                  # = the CPU request
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec shiftsweep sweep /sweep/sweeps/upshift-grid.toml
              --shard auto
              --out /sweep/out/part-${JOB_COMPLETION_INDEX}.csv
              --resume --quiet --backend cpu --precision f32
          resources:
            requests: { cpu: "4", memory: 2Gi }
            limits: { cpu: "4", memory: 2Gi }
          volumeMounts:
            - { name: sweep, mountPath: /sweep }
      volumes:
        - name: sweep
          persistentVolumeClaim:
            claimName: shiftsweep-sweep                   # ReadWriteMany: every pod writes its part
