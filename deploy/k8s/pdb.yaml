apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: hetuav
spec:
  minAvailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: hetuav}
