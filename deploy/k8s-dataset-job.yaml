# `stepover dataset` as a Kubernetes Indexed Job (docs/cluster.md): `completions` pods,
# each renders shard JOB_COMPLETION_INDEX of `--shards` (the scenes with index % N == K)
# into one folder on a volume that every pod mounts read-write.
#   kubectl apply -f deploy/k8s-dataset-job.yaml
#   kubectl wait --for=condition=complete job/stepover-dataset --timeout=6h
# Edit the image, the claim, the sweep and N (completions == --shards) to yours. A pod
# that fails is retried (backoffLimit) and resumes: complete scenes are verified by their
# SHA-256 and skipped, partial ones are redone. Rerunning the whole Job does the same.
apiVersion: batch/v1
kind: Job
metadata:
  name: stepover-dataset
  labels: {app: stepover, component: dataset}
spec:
  completionMode: Indexed  # sets JOB_COMPLETION_INDEX (0 .. completions-1) in each pod
  completions: 8           # the number of shards: keep equal to --shards below
  parallelism: 8           # pods at a time (any value <= completions)
  backoffLimit: 16         # retries over all indexes before the Job fails
  template:
    metadata:
      labels: {app: stepover, component: dataset}
    spec:
      restartPolicy: OnFailure  # a killed container restarts in its pod, same index
      containers:
        - name: dataset
          image: registry.example.org/stepover:latest  # an image with the stepover binary on PATH
          command: ["stepover", "dataset"]
          args:
            - /data/sweeps/my_sweep.json  # the sweep and its base scene, on the volume
            - --out
            - /data/datasets/my_sweep
            - --shards
            - "8"
            - --threads
            - "4"                         # match the CPU request
            - --quiet
          env:
            - name: STEPOVER_PROGRESS
              value: "0"
          resources:
            requests: {cpu: "4", memory: 2Gi}
            limits: {cpu: "4", memory: 4Gi}
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: stepover-data  # ReadWriteMany (NFS, CephFS, ...): every pod writes the folder
