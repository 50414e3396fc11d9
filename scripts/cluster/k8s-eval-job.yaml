# Kubernetes indexed Job for a sharded evaluation (docs/cluster.md):
#   kubectl apply -f scripts/cluster/k8s-eval-job.yaml
# Each pod runs one shard: Kubernetes sets JOB_COMPLETION_INDEX (0-based) in an indexed Job, and
# eval-shard.sh turns it into --shard K/N with K = index + 1. The shards write to a shared volume;
# merge them with scripts/cluster/merge.sh (e.g. a second Job, or kubectl cp and merge locally).
# A pod that fails is retried and resumes its shard (backoffLimitPerIndex).
apiVersion: batch/v1
kind: Job
metadata:
  name: trihelper-eval
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 10
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: eval
          # An image with the repository at /opt/trihelper and `trihelper` on PATH
          # (cargo install --path . in the image build).
          image: trihelper-rt:latest
          workingDir: /opt/trihelper
          command: ["bash", "scripts/cluster/eval-shard.sh"]
          args: ["--episodes", "1000", "--method", "trihelper"]
          env:
            - name: SHARDS
              value: "10"
            - name: OUT
              value: /results/eval
          resources:
            requests:
              cpu: "2"
              memory: 8Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: trihelper-results
